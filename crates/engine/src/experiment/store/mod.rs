//! Where results go on disk: the run log that every finished run is appended to
//! ([`runlog`]), the results files written from it, atomically and together
//! ([`commit`]), the lock every writer of a folder holds ([`lock`]) and the
//! recording that `amrlab replay` shows ([`replay`]).

pub mod commit;
pub mod lock;
pub mod replay;
pub mod runlog;
