//! # rig-io: the rig's wires
//!
//! CANopen-style protocol objects (NMT, SYNC, PDOs with E2E protection, heartbeat, EMCY),
//! the object dictionary ([`od`]) with its EDS/DCF files ([`eds`]) and SDO transfers ([`sdo`]),
//! buses (SocketCAN, in-process loopback, fault injection), the virtual actuators that play
//! the rig hardware, and the rig runtime that connects `rt-core` to them. [`run`] assembles
//! and runs a logged rig test (road runs and drive playback); [`playback`] maps a drive onto
//! the actuators and cuts the measured responses back out of a playback log.

// `unsafe` only where a module says why, on its declaration below.
#![deny(unsafe_code)]

pub mod canopen;
pub mod cia402;
pub mod e2e;
pub mod eds;
pub mod emcy;
pub mod frame;
pub mod pdo;
pub mod playback;

pub use frame::Frame;
pub mod actuator;
pub mod boot;
pub mod budget;
pub mod bus;
pub mod candump;
pub mod clock_probe;
pub mod daq;
pub mod dbc;
pub mod drive;
pub mod drive_od;
pub mod fault_reason;
pub mod master;
pub mod od;
pub mod response;
pub mod rig;
pub mod run;
pub mod runtime;
pub mod sdo;
// Reached as `rig_io::sdo::SdoAbort`.
mod sdo_abort;
// Installing a SIGINT/SIGTERM handler needs libc's sigaction; std has no safe wrapper. The
// handler only stores into an atomic.
#[allow(unsafe_code)]
mod signal;
pub mod virtual_rig;
