//! The shell layer: everything that touches the world — command line, configuration files,
//! SocketCAN sockets, the tokio runtime, signals and systemd.

pub mod cli;
pub mod cmd;
pub mod config;
pub mod control;
pub mod counters;
pub mod engine;
pub mod estimates_csv;
pub mod exit;
pub mod float_text;
pub mod input_encoder;
pub mod io;
pub mod log_reader;
pub mod membus;
pub mod output_map;
pub mod plot;
pub mod progress;
pub mod qualifier;
pub mod reason;
pub mod runtime;
pub mod scenario;
pub mod signal_map;
pub mod sim;
pub mod socketcan_bus;
pub mod systemd;
pub mod tx_queue;
pub mod units;
