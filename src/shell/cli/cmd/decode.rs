//! `roadmu decode --dbc F [LOG|-]`: candump -L lines to JSON lines
//! ([`crate::shell::formats::decode`] is the pipeline).

use std::fs::File;
use std::io::{self, Read};
use std::path::PathBuf;

use anyhow::Context;

use crate::shell::exit::bad_input;
use crate::shell::formats::decode::decode_stream;

/// Arguments of `roadmu decode`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The DBC file.
    #[arg(long)]
    pub dbc: PathBuf,
    /// candump -L log to decode; `-` or nothing reads stdin.
    pub log: Option<PathBuf>,
    /// Print value-table names (VAL_) instead of numbers where the DBC has one.
    #[arg(long)]
    pub choices: bool,
}

/// Decode the log; see the module docs.
pub fn run(args: Args) -> anyhow::Result<()> {
    let db = crate::shell::config::load_dbc_file(&args.dbc)?;
    let (mut input, input_name): (Box<dyn Read>, String) = match &args.log {
        None => (Box::new(io::stdin().lock()), "<stdin>".into()),
        Some(p) if p.as_os_str() == "-" => (Box::new(io::stdin().lock()), "<stdin>".into()),
        Some(p) => (
            Box::new(
                File::open(p)
                    .with_context(|| format!("opening log {}", p.display()))
                    .map_err(bad_input)?,
            ),
            p.display().to_string(),
        ),
    };
    let stdout = io::stdout();
    let mut sink = stdout.lock();
    let counts = match decode_stream(&db, &mut input, &mut sink, &input_name, args.choices) {
        Ok(c) => c,
        // A closed pipe (`| head`) is the reader's choice, not a failure.
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => return Ok(()),
        Err(e) => return Err(e).with_context(|| format!("decoding {input_name}")),
    };
    eprintln!(
        "roadmu decode: {} frames decoded, {} with ids not in {} skipped, {} RTR/error frames \
         skipped, {} malformed lines skipped",
        counts.decoded,
        counts.unknown,
        db.source_name(),
        counts.not_data,
        counts.bad_lines
    );
    Ok(())
}
