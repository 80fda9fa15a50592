//! # offline: from FE components to a modal vehicle model, and from modal logs to damage
//!
//! Data flows: FE component (built in or imported K/M) → Craig-Bampton reduction and
//! orthogonalization → vehicle assembly about static equilibrium → system modes → model
//! file loaded by `rt-core`; after a run, the logged modal coordinates → stress recovery →
//! rainflow and fatigue damage → reports. The specification is chapter 2 of the seed thesis.
//! On the rig side, `signal` (Welch spectra) and `drive_iteration` (H1 identification,
//! regularized inversion and RPC/TWR drive iteration, its report in `report::drive_iteration`)
//! turn target responses into drives.
#![forbid(unsafe_code)]

pub mod atomic;
pub mod campaign;
pub mod cb;
pub mod components;
pub mod drive_iteration;
pub mod eigen;
pub mod fatigue;
pub mod fe;
pub mod matrix_io;
pub mod mesh_io;
pub mod report;
pub mod signal;
pub mod sparse;
pub mod stress;
pub mod superelement;
pub mod vehicle;
