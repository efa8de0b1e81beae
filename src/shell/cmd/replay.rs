//! `roadmu replay <bus.log> [--config F] --out <est.csv>`: decode a candump log through the same
//! signal map, qualifiers, observer and event loop as the daemon, and write one row per observer
//! step in the `est.csv` layout of [`crate::shell::estimates_csv`] (read by `roadmu score`).
//!
//! With `--roughness segments.csv`, every road segment the daemon's roughness segmenters close
//! is written as one row per corner-segment ([`crate::shell::roughness_csv`]: window, odometer,
//! length, IRI, ISO 8608 class, validity); the segments still open at the end of the log are
//! written as Incomplete. `roadmu score --roughness` compares them with a simulation's truth.
//!
//! Time is the log's: ticks are synthesized on the log's own time grid, so a replay gives the
//! same result on any machine at any speed. The output frames the daemon would have sent can be
//! written as a candump log too (`--bus-out`).

use std::cell::RefCell;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::rc::Rc;
use std::time::Duration;

use anyhow::Context;

use crate::codec::candump::{self, LineError, Record, Timestamp};
use crate::codec::frame::Frame;
use crate::dynamics::observer::{Estimate, Validity};
use crate::shell::config::Config;
use crate::shell::control;
use crate::shell::counters::Counters;
use crate::shell::engine::{Engine, Tap};
use crate::shell::estimates_csv;
use crate::shell::exit::bad_input;
use crate::shell::io::{Sink, TimedFrame};
use crate::shell::membus::{IterSource, Ticked};
use crate::shell::progress::Progress;
use crate::shell::reason::Reasons;
use crate::shell::roughness_csv;
use crate::shell::roughness_monitor::SegmentRecord;
use crate::shell::runtime::{self, Hooks};
use crate::shell::systemd::Systemd;

/// Arguments of `roadmu replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// candump log (`candump -L` format) to replay.
    pub log: PathBuf,
    /// Configuration (default: the built-in config/roadmu.toml with dbc/roadmu.dbc).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where to write the estimates (CSV, one row per observer step).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the output frames the daemon would have sent, as a candump log.
    #[arg(long)]
    pub bus_out: Option<PathBuf>,
    /// Also write every road segment's roughness (IRI, ISO 8608 class, validity) as CSV, one
    /// row per corner-segment.
    #[arg(long, value_name = "CSV")]
    pub roughness: Option<PathBuf>,
}

/// Writes each observer step as a CSV row.
struct CsvTap {
    out: BufWriter<File>,
    row: String,
    rows: u64,
    error: Option<std::io::Error>,
    progress: Progress,
    frames_seen: Rc<RefCell<u64>>,
    /// `--roughness`: the writer and the rows written.
    rough: Option<(BufWriter<File>, u64)>,
}

impl Tap for CsvTap {
    fn estimate(&mut self, t: Duration, estimate: &Estimate<4>, reasons: &[Reasons; 4]) {
        let mut e = *estimate;
        // The row's time is the sample's frame time (the log's clock), and an input the daemon
        // rejected (timeout, E2E, range) marks the corner's validity as an input fault.
        e.t_s = t.as_secs_f64();
        for (c, r) in e.corners.iter_mut().zip(reasons) {
            if r.inputs != 0 {
                c.validity.insert(Validity::INPUT_FAULT);
            }
        }
        self.row.clear();
        estimates_csv::write_row(&mut self.row, &e);
        if self.error.is_none() {
            if let Err(err) = self.out.write_all(self.row.as_bytes()) {
                self.error = Some(err);
            }
        }
        self.rows += 1;
    }

    fn roughness(&mut self, segment: &SegmentRecord) {
        let Some((out, rows)) = self.rough.as_mut() else { return };
        self.row.clear();
        roughness_csv::write_row(&mut self.row, segment);
        if self.error.is_none() {
            if let Err(err) = out.write_all(self.row.as_bytes()) {
                self.error = Some(err);
            }
        }
        *rows += 1;
    }
}

impl Hooks for CsvTap {
    fn tick(&mut self, _t: Duration, _engine: &Engine) {
        self.progress.update(*self.frames_seen.borrow());
    }
}

/// Output frames as candump lines (or nowhere).
struct LogSink {
    out: Option<BufWriter<File>>,
    now: Rc<RefCell<Duration>>,
    line: Vec<u8>,
}

impl Sink for LogSink {
    fn send(&mut self, frame: &Frame, counters: &mut Counters) {
        counters.tx_frames += 1;
        if let Some(out) = self.out.as_mut() {
            let t = *self.now.borrow();
            let ts = Timestamp::new(t.as_secs(), t.subsec_nanos());
            self.line.clear();
            candump::write_record(&Record::new(ts, "roadmu", *frame), &mut self.line);
            let _ = out.write_all(&self.line);
        }
    }
}

/// Replay the log; see the module docs.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = Config::load(args.config.as_deref()).map_err(bad_input)?;
    for w in &cfg.warnings {
        tracing::warn!("{w}");
    }
    let text =
        std::fs::read(&args.log).with_context(|| format!("reading {}", args.log.display()))?;
    let text = String::from_utf8(text).map_err(|e| {
        bad_input(anyhow::anyhow!("{}: not a text candump log: {e}", args.log.display()))
    })?;
    let total_lines = text.lines().count() as u64;
    let file =
        File::create(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut out = BufWriter::new(file);
    writeln!(out, "{}", estimates_csv::header(&estimates_csv::VEHICLE_CORNERS))?;
    let bus_out = match &args.bus_out {
        Some(p) => Some(BufWriter::new(
            File::create(p).with_context(|| format!("creating {}", p.display()))?,
        )),
        None => None,
    };
    let rough = match &args.roughness {
        Some(p) => {
            if cfg.roughness.is_none() {
                return Err(bad_input(anyhow::anyhow!(
                    "--roughness {}: the configuration has [roughness] enabled = false",
                    p.display()
                )));
            }
            let mut w = BufWriter::new(
                File::create(p).with_context(|| format!("creating {}", p.display()))?,
            );
            writeln!(w, "{}", roughness_csv::HEADER)?;
            Some((w, 0))
        }
        None => None,
    };
    let frames_seen = Rc::new(RefCell::new(0u64));
    let parse_error: Rc<RefCell<Option<LineError>>> = Rc::new(RefCell::new(None));
    let now = Rc::new(RefCell::new(Duration::ZERO));
    let frames = {
        let (seen, err, now) = (frames_seen.clone(), parse_error.clone(), now.clone());
        candump::records(&text)
            .map_while(move |r| match r {
                Ok(rec) => {
                    *seen.borrow_mut() += 1;
                    let t = Duration::new(rec.timestamp.secs, rec.timestamp.nanos);
                    Some(TimedFrame { t, frame: rec.frame })
                }
                Err(e) => {
                    *err.borrow_mut() = Some(e);
                    None
                }
            })
            .inspect(move |f| {
                let mut n = now.borrow_mut();
                *n = (*n).max(f.t);
            })
    };
    let mut tap = CsvTap {
        out,
        row: String::new(),
        rows: 0,
        error: None,
        progress: Progress::new("replay", total_lines),
        frames_seen: frames_seen.clone(),
        rough,
    };
    let mut sink = LogSink { out: bus_out, now: now.clone(), line: Vec::new() };
    let tick = cfg.bus.tick;
    let rt = tokio::runtime::Builder::new_current_thread().enable_time().build()?;
    let mut outcome = rt.block_on(async {
        let mut source = IterSource::new(Ticked::new(frames, tick));
        let (_ctl, mut rx) = control::channel();
        runtime::run(&mut source, &mut sink, cfg, &mut rx, &mut tap, &mut Systemd::disabled()).await
    });
    tap.progress.finish();
    outcome.engine.finish_roughness(&mut tap);
    if let Some(e) = parse_error.borrow_mut().take() {
        drop(tap);
        let _ = std::fs::remove_file(&args.out);
        return Err(bad_input(anyhow::anyhow!("{}: {e}", args.log.display())));
    }
    if let Some(e) = tap.error.take() {
        return Err(anyhow::Error::new(e).context(format!("writing {}", args.out.display())));
    }
    tap.out.flush().with_context(|| format!("writing {}", args.out.display()))?;
    if let Some(o) = sink.out.as_mut() {
        o.flush()?;
    }
    if let (Some((w, rows)), Some(p)) = (tap.rough.as_mut(), &args.roughness) {
        w.flush().with_context(|| format!("writing {}", p.display()))?;
        eprintln!("replay: {rows} road segments -> {}", p.display());
        eprint!("{}", outcome.engine.roughness().summary());
    }
    let c = outcome.engine.counters();
    eprintln!(
        "replay: {} frames, {} observer steps -> {} ({} rows); {}",
        *frames_seen.borrow(),
        c.observer_steps,
        args.out.display(),
        tap.rows,
        c
    );
    for (name, q) in outcome.engine.input_qualifiers() {
        if q != crate::shell::qualifier::Qualifier::Valid {
            eprintln!("replay: input {name} ended {q}");
        }
    }
    Ok(())
}
