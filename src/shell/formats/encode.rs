//! The pipeline of `roadmu encode --dbc <file> <message> name=value …`: one frame in cansend syntax
//! (`110#0011…`, `123##0…` for payloads over 8 bytes), so that
//! `cansend vcan0 $(roadmu encode --dbc car.dbc SPEED VehicleSpeed=12.5)` works.
//!
//! * `<message>` is a message name or an id (`0x110`, `272`).
//! * `value` is a number or a value-table name. Signals not given are encoded as raw 0.
//! * Values are checked against the DBC `[min|max]` (`--no-range-check`: only against the
//!   bits); a value that does not fit is an error naming the signal, never a wrap.
//! * A message with an `E2EProfile` gets its alive counter (`--counter`, default 0) and CRC
//!   written last, over the encoded payload (`--no-e2e` leaves the signals as given).
//!
//! `--json <file|->` instead re-encodes `roadmu decode` output (one JSON object per line) into
//! candump -L lines: `roadmu decode --dbc a.dbc log | roadmu encode --dbc a.dbc --json -`.

use std::io::{self, BufRead, BufReader, Write};
use std::path::PathBuf;

use anyhow::{anyhow, bail, Context};

use crate::codec::candump::{self, Record, Timestamp};
use crate::codec::dbc::{Database, MessagePlan, RangeCheck};
use crate::codec::frame::Frame;
use crate::shell::exit::bad_input;

/// The message `key` names: a message name, or an id in decimal or `0x` hex.
pub fn find_message<'a>(db: &'a Database, key: &str) -> anyhow::Result<&'a MessagePlan> {
    if let Some(m) = db.message_by_name(key) {
        return Ok(m);
    }
    let num = match key.strip_prefix("0x").or_else(|| key.strip_prefix("0X")) {
        Some(hex) => u32::from_str_radix(hex, 16).ok(),
        None => key.parse().ok(),
    };
    num.and_then(|n| db.messages().iter().find(|m| m.id().raw() == n)).ok_or_else(|| {
        bad_input(anyhow!("{}: no message named or numbered {key:?}", db.source_name()))
    })
}

/// Values for every signal of a message: physical values (unset signals: raw 0), and for
/// identity integer signals given as integers, the exact integer (beyond 2^53 a double is not).
#[derive(Debug)]
pub struct Values {
    physical: Vec<f64>,
    exact: Vec<Option<i128>>,
}

impl Values {
    fn defaults(plan: &MessagePlan) -> Self {
        Self {
            physical: plan.signals().iter().map(|s| s.raw_to_physical(0)).collect(),
            exact: vec![None; plan.signal_count()],
        }
    }

    /// Set signal `i` from text: an integer (exact for identity integer signals), a number,
    /// or a value-table name.
    fn set_text(&mut self, plan: &MessagePlan, i: usize, text: &str) -> anyhow::Result<()> {
        let s = &plan.signals()[i];
        let text = text.trim();
        if s.is_identity_integer() {
            if let Ok(x) = text.parse::<i128>() {
                self.exact[i] = Some(x);
                self.physical[i] = x as f64;
                return Ok(());
            }
        }
        self.physical[i] = match text.parse::<f64>() {
            Ok(v) => v,
            Err(_) => match s.choice_raw(text) {
                Some(raw) => s.raw_to_physical(raw as u64),
                None => {
                    let names: Vec<&str> = s.choices().iter().map(|(_, n)| n.as_str()).collect();
                    return Err(bad_input(anyhow!(
                        "signal {}: {text:?} is neither a number nor one of its value names{}",
                        s.name(),
                        if names.is_empty() {
                            String::new()
                        } else {
                            format!(" ({})", names.join(", "))
                        }
                    )));
                }
            },
        };
        self.exact[i] = None;
        Ok(())
    }
}

/// Parse `name=value` assignments (unset signals: raw 0).
pub fn values_from_args(plan: &MessagePlan, args: &[String]) -> anyhow::Result<Values> {
    let mut values = Values::defaults(plan);
    let mut given = vec![false; plan.signal_count()];
    for a in args {
        let (name, text) =
            a.split_once('=').ok_or_else(|| bad_input(anyhow!("{a:?}: expected name=value")))?;
        let i = plan.signal_index(name).ok_or_else(|| {
            let names: Vec<&str> = plan.signals().iter().map(|s| s.name()).collect();
            bad_input(anyhow!(
                "message {} has no signal {name:?}; its signals: {}",
                plan.name(),
                names.join(", ")
            ))
        })?;
        values.set_text(plan, i, text)?;
        given[i] = true;
    }
    let active = plan.active_signals(&values.physical);
    for (i, &g) in given.iter().enumerate() {
        if g && !active.contains(i) {
            let s = &plan.signals()[i];
            let why = match s.multiplexed_by() {
                Some(c) => format!(
                    "it is multiplexed by {} = {:?}, which the given values do not select",
                    plan.signals()[c.selector()].name(),
                    c.ranges()
                ),
                None => format!("it lies beyond the {}-byte message", plan.length()),
            };
            bail!(bad_input(anyhow!("signal {} is not sent: {why}", s.name())));
        }
    }
    Ok(values)
}

/// Encode one message's values and apply E2E; returns the frame.
pub fn encode_frame(
    plan: &MessagePlan,
    values: &Values,
    check: RangeCheck,
    counter: Option<u16>,
) -> anyhow::Result<Frame> {
    let fail =
        |e: crate::codec::dbc::EncodeError| bad_input(anyhow!("message {}: {e}", plan.name()));
    let active = plan.active_signals(&values.physical);
    let mut raws = vec![0u64; plan.signal_count()];
    for i in active.iter() {
        let s = &plan.signals()[i];
        raws[i] = match values.exact[i] {
            Some(x) => {
                if check == RangeCheck::MinMax && s.has_range() {
                    // Checks [min|max] only; the exact integer is encoded below.
                    let v = x as f64;
                    if v < s.min() || v > s.max() {
                        s.physical_to_raw(v, true).map_err(fail)?;
                    }
                }
                s.integer_to_raw(x).map_err(fail)?
            }
            None => {
                s.physical_to_raw(values.physical[i], check == RangeCheck::MinMax).map_err(fail)?
            }
        };
    }
    plan.encode_raw_frame(&raws, counter).map_err(fail)
}

/// One `roadmu decode` output object.
#[derive(Debug, serde::Deserialize)]
struct DecodedLine {
    t: f64,
    iface: String,
    id: u32,
    #[serde(default)]
    extended: bool,
    message: String,
    signals: serde_json::Map<String, serde_json::Value>,
}

pub fn encode_json(
    db: &Database,
    path: &PathBuf,
    check: RangeCheck,
    counter: Option<u16>,
) -> anyhow::Result<()> {
    let name = path.display().to_string();
    let input: Box<dyn io::Read> = if path.as_os_str() == "-" {
        Box::new(io::stdin().lock())
    } else {
        Box::new(
            std::fs::File::open(path)
                .with_context(|| format!("opening {name}"))
                .map_err(bad_input)?,
        )
    };
    let reader = BufReader::with_capacity(1 << 20, input);
    let stdout = io::stdout();
    let mut sink = io::BufWriter::with_capacity(1 << 18, stdout.lock());
    let mut out = Vec::with_capacity(256);
    for (n, line) in reader.lines().enumerate() {
        let line = line.with_context(|| format!("reading {name}"))?;
        if line.trim().is_empty() {
            continue;
        }
        let at = || format!("{name}:{}", n + 1);
        let d: DecodedLine = serde_json::from_str(&line)
            .with_context(|| format!("{}: expected a roadmu decode JSON object", at()))
            .map_err(bad_input)?;
        let plan = db
            .message_by_name(&d.message)
            .filter(|m| m.id().raw() == d.id && m.id().is_extended() == d.extended)
            .ok_or_else(|| {
                bad_input(anyhow!(
                    "{}: message {} (id {}) not in {}",
                    at(),
                    d.message,
                    d.id,
                    db.source_name()
                ))
            })?;
        let mut values = Values::defaults(plan);
        for (k, v) in &d.signals {
            let i = plan.signal_index(k).ok_or_else(|| {
                bad_input(anyhow!("{}: message {} has no signal {k}", at(), plan.name()))
            })?;
            let s = &plan.signals()[i];
            match v {
                serde_json::Value::Number(x) => {
                    values.set_text(plan, i, &x.to_string()).with_context(at)?;
                }
                serde_json::Value::Null => values.physical[i] = f64::NAN,
                serde_json::Value::String(label) => {
                    let raw = s.choice_raw(label).ok_or_else(|| {
                        bad_input(anyhow!("{}: {k}: unknown value name {label:?}", at()))
                    })?;
                    values.physical[i] = s.raw_to_physical(raw as u64);
                }
                other => {
                    bail!(bad_input(anyhow!("{}: {k}: expected a number, found {other}", at())))
                }
            }
        }
        let frame = encode_frame(plan, &values, check, counter).with_context(at)?;
        let secs = d.t.max(0.0).trunc();
        let nanos = ((d.t.max(0.0) - secs) * 1e9).round().min(999_999_999.0) as u32;
        let rec = Record::new(Timestamp::new(secs as u64, nanos), &d.iface, frame);
        out.clear();
        candump::write_record(&rec, &mut out);
        match sink.write_all(&out) {
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => return Ok(()),
            r => r.context("writing to stdout")?,
        }
    }
    match sink.flush() {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("writing to stdout"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn db() -> Database {
        Database::from_text(include_str!("../../../dbc/roadmu.dbc"), "roadmu.dbc").unwrap().0
    }

    #[test]
    fn encodes_with_e2e_and_checks_ranges() {
        let db = db();
        let plan = find_message(&db, "0x140").unwrap();
        assert_eq!(plan.name(), "VEHICLE_SPEED");
        let values = values_from_args(plan, &["VehicleSpeed=12.5".into()]).unwrap();
        let frame = encode_frame(plan, &values, RangeCheck::MinMax, Some(3)).unwrap();
        let d = frame.data();
        assert_eq!(&d[1..4], &[0x03, 0xD4, 0x30], "counter 3, 12500 = 0x30D4");
        let mut rx = crate::codec::e2e::E2eChecker::new(plan.e2e().unwrap(), 1);
        assert_eq!(rx.check(d), crate::codec::e2e::E2eStatus::Initial);
        let e = values_from_args(plan, &["VehicleSpeed=70".into()])
            .and_then(|v| encode_frame(plan, &v, RangeCheck::MinMax, None))
            .unwrap_err();
        assert!(format!("{e:#}").contains("outside its range"), "{e:#}");
        assert!(values_from_args(plan, &["Nope=1".into()]).is_err());
        assert!(values_from_args(plan, &["VehicleSpeed".into()]).is_err());
        assert!(find_message(&db, "NOPE").is_err());
    }
}
