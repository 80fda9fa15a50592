//! # profiles: road surfaces for the virtual proving ground
//!
//! What a test engineer drives on, as data. Data flows one way:
//! road model (stochastic or deterministic) → height samples on a grid → analysis
//! (PSD, ISO 8608 class, kurtosis) and files (OpenCRG for simulation, RPC III / CSV drive
//! files for a 4-poster rig). The specification is chapter 4 of the seed thesis.
//!
//! The contact (tire-envelope) filter used for drive files lives in `rt-core`, so that the
//! drive file and the real-time tire see the same effective road.
//!
//! Determinism: a seed gives the same bytes on every machine. Variates are drawn from
//! ChaCha20 by [`laplace`]'s samplers with `libm`, every transcendental function on the way to
//! a file is `libm`'s, and FFTs run without rustfft's CPU-selected SIMD kernels;
//! `tests/golden_roads.rs` pins the bytes.
#![forbid(unsafe_code)]

pub mod belgian;
pub mod crg;
pub mod generate;
pub mod laplace;
pub mod moving_average;
pub mod multivariate;
pub mod obstacle;
pub mod preset;
pub mod psd;
pub mod road_file;
pub mod rough;
pub mod special;
pub mod spectrum;
pub mod surface;

pub use error::RoadError;
pub use generate::{Grid, Model, generate};
pub use road_file::{load_road, read_road};
pub use surface::Surface;
pub mod drive;
pub mod error;
pub mod rpc3;
