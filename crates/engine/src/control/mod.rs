//! Controllers of the execution level (seed sec. 4.4-4.5): the PID (Eq. 10-12), the
//! virtual sensors over the final image (Eq. 8-9, 13-14), the AMR's path follower, the
//! dynamic obstacles' patrol, and the collision-cone avoidance (Eq. 15-21). They read poses
//! and write motor commands only, so the simulated world and the micro:bit link share them.

pub mod amr;
pub mod avoid;
pub mod follow;
pub mod guard;
pub mod patrol;
pub mod pid;
pub mod route;
pub mod sensors;
