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
pub mod frame_check;
pub mod input_encoder;
pub mod io;
pub mod line_chunks;
pub mod link;
pub mod log_reader;
pub mod mem_iface;
pub mod membus;
pub mod output_map;
pub mod plot;
pub mod progress;
pub mod qualifier;
pub mod reason;
pub mod roughness_csv;
pub mod roughness_monitor;
pub mod roughness_score;
pub mod runtime;
pub mod scenario;
pub mod sender_clock;
pub mod signal_map;
pub mod sim;
pub mod socketcan_bus;
pub mod systemd;
pub mod text_buf;
pub mod tx_queue;
pub mod units;
