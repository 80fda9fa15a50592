//! Command groups of the `vpg` tool, one module each.
pub mod log;
pub mod rig;
