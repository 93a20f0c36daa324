//! The subcommands' work, one file each; `main.rs` only parses and dispatches.

pub mod calibrate;
pub mod firmware;
pub mod link;
pub mod man;
pub mod map;
pub mod map_image;
pub mod merge;
pub mod new;
pub mod outdir;
pub mod plot;
pub mod progress;
pub mod replay;
pub mod rig;
pub mod run;
pub mod scen;
pub mod signals;
pub mod track;

use std::io::IsTerminal;

/// A user-facing failure and its exit code.
pub struct Failure {
    pub code: u8,
    pub message: String,
}

pub fn bad_input(message: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: message.to_string(),
    }
}

pub fn failed(message: impl std::fmt::Display) -> Failure {
    Failure {
        code: 1,
        message: message.to_string(),
    }
}

pub fn tui_failure(e: amrlab::tui::TuiError) -> Failure {
    Failure {
        code: e.exit_code(),
        message: amrlab_engine::text::printable_lines(&e.to_string()),
    }
}

/// A progress bar on stderr counting `unit`, or none when stderr is not a terminal (a
/// script's log should not fill with redraws).
pub fn progress_bar(len: u64, unit: &str, message: String) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(len);
        let template = format!(
            "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ~{{eta}} left"
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_message(message);
        b
    })
}
