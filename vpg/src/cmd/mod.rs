//! Command groups of the `vpg` tool, one module each.
pub mod campaign;
pub mod demo;
pub mod fatigue;
pub mod log;
pub mod model;
pub mod model_mesh;
pub mod model_reduce;
pub mod rig;
pub mod rig_common;
pub mod rig_io;
pub mod rig_iterate;
pub mod rig_play;
pub mod road;
pub mod stress;
pub mod tires;
