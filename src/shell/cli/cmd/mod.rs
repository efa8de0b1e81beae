//! One file per subcommand: its clap arguments (`Args`) and its body (`run`).

pub mod check_config;
pub mod completions;
pub mod dbc;
pub mod decode;
pub mod encode;
pub mod man;
pub mod replay;
pub mod run;
pub mod score;
pub mod simulate;
