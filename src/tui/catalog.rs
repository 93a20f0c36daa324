//! The experiment browser's state: every `*.toml` in a folder, loaded, with its error when
//! it does not load (listed, never fatal).

use amrlab_engine::experiment::spec::{self, Experiment};
use std::path::{Path, PathBuf};

pub struct Entry {
    pub file: PathBuf,
    pub experiment: Result<Experiment, String>,
}

impl Entry {
    /// The experiment's name, or the file name for a bad file.
    pub fn title(&self) -> String {
        match &self.experiment {
            Ok(e) => e.name.clone(),
            Err(_) => self
                .file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        }
    }
}

pub struct Catalog {
    pub dir: PathBuf,
    pub entries: Vec<Entry>,
    pub selected: usize,
    /// Why the folder itself could not be read, if so.
    pub problem: Option<String>,
}

impl Catalog {
    /// Load every `*.toml` of `dir`, sorted by file name.
    pub fn scan(dir: &Path) -> Catalog {
        let mut files: Vec<PathBuf> = Vec::new();
        let problem = match std::fs::read_dir(dir) {
            Ok(rd) => {
                files.extend(
                    rd.filter_map(|e| e.ok().map(|e| e.path()))
                        .filter(|p| p.extension().is_some_and(|x| x == "toml")),
                );
                files.sort();
                if files.is_empty() {
                    Some(format!("no *.toml experiment files in {}", dir.display()))
                } else {
                    None
                }
            }
            Err(e) => Some(format!(
                "cannot read {}: {e} (run amrlab from the project folder, or `amrlab tui FILE.toml`)",
                dir.display()
            )),
        };
        let entries = files
            .into_iter()
            .map(|file| Entry {
                experiment: spec::load(&file).map_err(|e| e.to_string()),
                file,
            })
            .collect();
        Catalog {
            dir: dir.to_path_buf(),
            entries,
            selected: 0,
            problem,
        }
    }

    /// Read the folder again (files added, changed, fixed or removed), keeping the
    /// selected file selected when it is still there.
    pub fn reload(&mut self) {
        let keep = self.current().map(|e| e.file.clone());
        *self = Catalog::scan(&self.dir);
        if let Some(f) = keep {
            self.select_file(&f);
        }
    }

    /// Select `file` if it is listed.
    pub fn select_file(&mut self, file: &Path) {
        if let Some(i) = self.entries.iter().position(|e| e.file == file) {
            self.selected = i;
        }
    }

    pub fn next(&mut self) {
        if !self.entries.is_empty() {
            self.selected = (self.selected + 1) % self.entries.len();
        }
    }

    pub fn prev(&mut self) {
        if !self.entries.is_empty() {
            self.selected = (self.selected + self.entries.len() - 1) % self.entries.len();
        }
    }

    pub fn current(&self) -> Option<&Entry> {
        self.entries.get(self.selected)
    }
}
