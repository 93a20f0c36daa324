//! The experiment browser's state: the subfolders and `*.toml` files of a folder, each
//! file loaded (a file that does not load is listed with its error, never fatal); `enter`
//! on a subfolder goes in, `esc` back up to the folder the browser was opened on.

use super::component::Live;
use amrlab_engine::experiment::spec::{self, Experiment};
use std::path::{Component, Path, PathBuf};

pub enum Item {
    /// A subfolder holding experiment files (directly), and how many.
    Folder {
        experiments: usize,
    },
    File(Result<Box<Experiment>, String>),
}

pub struct Entry {
    pub path: PathBuf,
    pub item: Item,
}

impl Entry {
    /// How the list shows it: the file or folder name, and for an experiment whose `name`
    /// is not its file's, the name beside it.
    pub fn title(&self) -> String {
        let file = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        match &self.item {
            Item::Folder { experiments } => format!("{file}/  {experiments} experiments"),
            Item::File(Ok(e)) => {
                let stem = self.path.file_stem().map(|s| s.to_string_lossy());
                if stem.as_deref() == Some(e.name.as_str()) {
                    file
                } else {
                    format!("{file}  ({})", e.name)
                }
            }
            Item::File(Err(_)) => file,
        }
    }

    pub fn experiment(&self) -> Option<&Result<Box<Experiment>, String>> {
        match &self.item {
            Item::File(r) => Some(r),
            Item::Folder { .. } => None,
        }
    }
}

pub struct Catalog {
    /// The folder the browser was opened on; `esc` goes no higher.
    pub root: PathBuf,
    /// The folder listed now.
    pub dir: PathBuf,
    pub entries: Vec<Entry>,
    pub selected: usize,
    /// Why the folder itself could not be read, if so.
    pub problem: Option<String>,
}

/// `p` with `.` left out and each `..` taking the folder before it away where there is
/// one, for showing (`experiments/../maps/x.map` is `maps/x.map`); links are not
/// resolved, so the path names the same file only for display.
pub fn clean_path(p: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

fn is_toml(p: &Path) -> bool {
    p.extension().is_some_and(|x| x == "toml") && p.is_file()
}

fn list(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    paths.sort();
    Ok(paths)
}

impl Catalog {
    /// The browser opened on `dir`.
    pub fn scan(dir: &Path) -> Catalog {
        Catalog::scan_in(dir, dir)
    }

    /// `dir`, a folder at or below `root`, listed: subfolders that hold experiment files
    /// first, then the files, each by name.
    fn scan_in(root: &Path, dir: &Path) -> Catalog {
        let (entries, problem) = match list(dir) {
            Ok(paths) => {
                let folders = paths.iter().filter(|p| p.is_dir()).filter_map(|p| {
                    let n = list(p).ok()?.iter().filter(|f| is_toml(f)).count();
                    (n > 0).then(|| Entry {
                        path: p.clone(),
                        item: Item::Folder { experiments: n },
                    })
                });
                let files = paths.iter().filter(|p| is_toml(p)).map(|p| Entry {
                    path: p.clone(),
                    item: Item::File(spec::load(p).map(Box::new).map_err(|e| e.to_string())),
                });
                let entries: Vec<Entry> = folders.chain(files).collect();
                let problem = entries.is_empty().then(|| {
                    format!(
                        "no *.toml experiment files in {}",
                        clean_path(dir).display()
                    )
                });
                (entries, problem)
            }
            Err(e) => (
                Vec::new(),
                Some(format!(
                    "cannot read {}: {e} (run amrlab from the project folder, or `amrlab tui FILE.toml`)",
                    clean_path(dir).display()
                )),
            ),
        };
        Catalog {
            root: root.to_path_buf(),
            dir: dir.to_path_buf(),
            entries,
            selected: 0,
            problem,
        }
    }

    /// Read the folder again (files added, changed, fixed or removed), keeping the
    /// selected entry selected when it is still there.
    pub fn reload(&mut self) {
        let keep = self.current().map(|e| e.path.clone());
        *self = Catalog::scan_in(&self.root, &self.dir);
        if let Some(f) = keep {
            self.select(&f);
        }
    }

    /// Select the entry of `path` if it is listed.
    pub fn select(&mut self, path: &Path) {
        if let Some(i) = self.entries.iter().position(|e| e.path == path) {
            self.selected = i;
        }
    }

    /// Into the selected folder; false when a file is selected.
    pub fn enter(&mut self) -> bool {
        let Some(Entry {
            path,
            item: Item::Folder { .. },
        }) = self.current()
        else {
            return false;
        };
        let path = path.clone();
        *self = Catalog::scan_in(&self.root, &path);
        true
    }

    /// Up to the parent folder, the one just left selected; false at the root.
    pub fn up(&mut self) -> bool {
        if self.dir == self.root {
            return false;
        }
        let Some(parent) = self.dir.parent().map(Path::to_path_buf) else {
            return false;
        };
        let left = self.dir.clone();
        *self = Catalog::scan_in(&self.root, &parent);
        self.select(&left);
        true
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

impl Live for Catalog {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_shown_clean() {
        for (p, want) in [
            ("experiments/../maps/static.map", "maps/static.map"),
            ("./a/./b", "a/b"),
            ("../x", "../x"),
            ("a/..", "."),
            ("/../etc", "/etc"),
            ("a/../../b", "../b"),
        ] {
            assert_eq!(clean_path(Path::new(p)), Path::new(want), "{p}");
        }
    }

    #[test]
    fn subfolders_are_listed_before_files_and_entered() {
        let mut cat = Catalog::scan(Path::new("experiments"));
        let titles: Vec<String> = cat.entries.iter().map(Entry::title).collect();
        assert!(titles[0].starts_with("generalisation/  "), "{titles:?}");
        assert!(titles.contains(&"fig1.toml".to_string()), "{titles:?}");
        assert!(cat.enter());
        assert!(cat.dir.ends_with("generalisation"));
        assert!(cat.current().is_some_and(|e| e.experiment().is_some()));
        assert!(cat.up());
        assert_eq!(cat.selected, 0, "the folder just left is selected");
        assert!(!cat.up(), "not above the folder opened");
    }
}
