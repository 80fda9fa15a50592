//! The host integration tests, one test binary.
//!
//! Each module was its own test binary once: 31 links of the whole workspace (every
//! dependency, line tables), about 4.5 s of a 2-core machine each in a cold build's timings.
//! Here they are linked once, and share one pool of test threads, so a slow module no longer
//! leaves a core idle at the end of its binary.
//!
//! Kept apart as their own binaries, in `tests/tests/`: `rt_alloc` and `fuzz_regressions`
//! install a counting global allocator (other tests' threads would allocate through it),
//! `soak` runs 12 s of the realtime loop alone and installs the loop's allocation counter,
//! `campaign_slurm` runs under `scripts/with-slurm`, and the `vcan_*` tests run one binary
//! after another in the vcan guest (they share `vcan0` and its node ids).
//! Each module's own doc says what it tests; `cargo test --test host <module>::` runs one.

mod biw_study_cli;
mod body_accel;
mod campaign;
mod cli_edges;
mod cli_safety;
mod crash_log;
mod damper_chatter;
mod drive_safety;
mod fatigue_cli;
mod fault_campaign;
mod halfcar;
mod mesh_cli;
mod model_cli;
mod model_reduce_cli;
mod report_browser;
mod residual_flex;
mod rig_faults;
mod rig_iterate;
mod rig_modes;
mod rig_play;
mod rig_response;
mod rig_silent_controller;
mod rig_stop_reason;
mod road_cli;
mod rpc3_peer;
mod rt_run;
mod rt_tires;
mod shipped_rigs;
mod speed_hold;
mod stress_cli;
mod tires_cli;
mod tires_step_study;
mod virtual_rig_nmt;
