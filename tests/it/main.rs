//! The integration tests, one binary (each extra test binary relinks the whole crate):
//! a module per area. Shared helpers: `common` (running the binary), `link_support` (the
//! emulator on a pseudo-terminal), `mask` (timings masked out of outputs),
//! `vision_support` (rendered camera sequences).

mod accounting;
mod cli_bad_input;
mod cli_emulate;
mod cli_firmware;
mod cli_limits;
mod cli_make;
mod cli_out_safety;
mod cli_resume;
mod cli_run;
mod cli_sweep;
mod cli_vision;
mod common;
mod docs;
mod execution;
mod fuzz;
mod generalisation;
mod link_camera;
mod link_emulator_input;
mod link_estop;
mod link_experiment;
mod link_faults;
mod link_lab;
mod link_latency;
mod link_protocol;
mod link_pty;
mod link_ready;
mod link_support;
mod mask;
mod metric_added;
mod out_folders;
mod plots;
mod scen;
mod tui_fixtures;
mod tui_keys;
mod tui_lost;
mod tui_replay;
mod tui_signals;
mod tui_snapshots;
mod vision_lens;
mod vision_support;
mod vision_track;
