//! Where results go on disk: the run log that every finished run is appended to
//! ([`runlog`]) and the results files written from it, atomically and together
//! ([`commit`]); and the recording that `amrlab replay` shows ([`replay`]).

pub mod commit;
pub mod replay;
pub mod runlog;
