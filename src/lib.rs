//! roadmu: per-wheel road profile ζ and tire–road friction μ estimation for vehicle gateways.
//!
//! The crate has three layers; imports point inward only (see `ARCHITECTURE.md`):
//!
//! * [`dynamics`] — the core: vehicle model, observer, plant simulator, road roughness.
//!   Pure functions and plain structs; no I/O, no async, no clocks, no allocation inside a step.
//! * [`codec`] — DBC loading into compiled plans, frame encode/decode, end-to-end protection,
//!   candump log reading and writing. Pure: byte slices in, byte slices out.
//! * [`shell`] — configuration, signal mapping, SocketCAN I/O, the tokio runtime, systemd, CLI.
//!
//! `dynamics` imports nothing from the other two; `codec` imports nothing from `shell`. The
//! `daemon` feature (default) builds `shell` and the binary; without it the crate is the pure
//! core and codec with three dependencies (can-dbc, nalgebra, thiserror) and pest for errors.

pub mod codec;
pub mod dynamics;
pub mod gateway;
/// The shell needs the `daemon` feature (on by default); its config loader alone needs only
/// the `config` feature (the fuzz targets build with that).
#[cfg(feature = "config")]
pub mod shell;
