//! The codec layer: DBC databases compiled into decode/encode plans, CAN frame payload encode and
//! decode, AUTOSAR-style end-to-end protection, candump log lines, and the other CAN log formats
//! (Vector ASC and BLF, PEAK TRC, ASAM MDF4 bus logging: `logs`).
//!
//! Invariants: byte slices and strings in, values and byte vectors out; no I/O (callers read the
//! files), no clocks, no async; nothing panics on malformed input — it is an error value.

pub mod candump;
pub mod dbc;
pub mod e2e;
pub mod frame;
pub mod logs;
