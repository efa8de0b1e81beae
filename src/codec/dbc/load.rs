//! DBC text → [`Database`]: parse with can-dbc, then validate and compile every message once.
//!
//! What can-dbc leaves to us, handled here with the DBC line in every message:
//! * ids: a `BO_` id without the extended flag (bit 31) above 0x7FF is not a standard id. If it
//!   fits 29 bits it is taken as extended (the writer forgot the flag; a warning says so),
//!   otherwise the message is skipped with a warning. can-dbc also truncates such ids to 16
//!   bits, so ids are re-read from the text ([`LineIndex`]).
//! * signals: width 1..=64, inside a 64-byte payload, float types only with 32/64 bits.
//! * multiplexing resolved as cantools does (see [`crate::codec::dbc::mux`]).
//! * attributes: `GenMsgCycleTime` (ms), `E2EProfile` (ENUM "None","P01","P02","P05","P11",
//!   by index or by name) and `E2EDataID` (INT), each falling back to `BA_DEF_DEF_`.

use std::collections::HashMap;
use std::sync::Arc;

use can_dbc::{
    AttributeDefinition, AttributeValue, AttributeValueType, Comment, Dbc, MessageId,
    MultiplexIndicator, NumericValue, SignalExtendedValueType, ValueDescription,
};

use crate::codec::dbc::database::Database;
use crate::codec::dbc::error::{DbcError, Warning};
use crate::codec::dbc::lines::{LineIndex, MessageLine};
use crate::codec::dbc::mux::{MuxCondition, MAX_SIGNALS};
use crate::codec::dbc::plan::MessagePlan;
use crate::codec::dbc::signal::{ByteOrder, Layout, SignalPlan, ValueType};
use crate::codec::e2e::{E2eSpec, Profile};
use crate::codec::frame::{CanId, MAX_DATA_LEN, MAX_EXTENDED_ID, MAX_STANDARD_ID};

const EXTENDED_FLAG: u64 = 1 << 31;

/// Everything the compiler looks up by (message, signal) or (message, attribute), indexed once
/// so that loading stays linear in the file size.
struct Lookups<'a> {
    choices: HashMap<(MessageId, &'a str), &'a [can_dbc::ValDescription]>,
    value_types: HashMap<(MessageId, &'a str), SignalExtendedValueType>,
    msg_comments: HashMap<MessageId, &'a str>,
    sig_comments: HashMap<(MessageId, &'a str), &'a str>,
    mux_ext: HashMap<MessageId, Vec<&'a can_dbc::ExtendedMultiplex>>,
    msg_attrs: HashMap<(MessageId, &'a str), &'a AttributeValue>,
    defaults: HashMap<&'a str, &'a AttributeValue>,
    e2e_enum: Vec<&'a str>,
    /// `BA_ "SystemMessageLongSymbol" BO_ <id> "<name>"` (Vector CANdb++ names over 32 chars).
    msg_long: HashMap<MessageId, &'a str>,
    /// `BA_ "SystemSignalLongSymbol" SG_ <id> <signal> "<name>"`.
    sig_long: HashMap<(MessageId, &'a str), &'a str>,
}

/// The text of a string attribute value that is not empty.
fn long_symbol(v: &AttributeValue) -> Option<&str> {
    match v {
        AttributeValue::String(s) if !s.is_empty() => Some(s.as_str()),
        _ => None,
    }
}

impl<'a> Lookups<'a> {
    fn new(dbc: &'a Dbc) -> Self {
        let mut choices = HashMap::new();
        for vd in &dbc.value_descriptions {
            if let ValueDescription::Signal { message_id, name, value_descriptions } = vd {
                choices
                    .entry((*message_id, name.as_str()))
                    .or_insert(value_descriptions.as_slice());
            }
        }
        let value_types = dbc
            .signal_extended_value_type_list
            .iter()
            .map(|v| ((v.message_id, v.signal_name.as_str()), v.signal_extended_value_type))
            .collect();
        let mut msg_comments = HashMap::new();
        let mut sig_comments = HashMap::new();
        for c in &dbc.comments {
            match c {
                Comment::Message { id, comment } => {
                    msg_comments.entry(*id).or_insert(comment.as_str());
                }
                Comment::Signal { message_id, name, comment } => {
                    sig_comments.entry((*message_id, name.as_str())).or_insert(comment.as_str());
                }
                _ => {}
            }
        }
        let mut mux_ext: HashMap<MessageId, Vec<_>> = HashMap::new();
        for e in &dbc.extended_multiplex {
            mux_ext.entry(e.message_id).or_default().push(e);
        }
        let msg_attrs = dbc
            .attribute_values_message
            .iter()
            .map(|a| ((a.message_id, a.name.as_str()), &a.value))
            .collect();
        let defaults = dbc.attribute_defaults.iter().map(|d| (d.name.as_str(), &d.value)).collect();
        let e2e_enum = dbc
            .attribute_definitions
            .iter()
            .find_map(|d| match d {
                AttributeDefinition::Message(name, AttributeValueType::Enum(vals))
                    if name == "E2EProfile" =>
                {
                    Some(vals.iter().map(String::as_str).collect())
                }
                _ => None,
            })
            .unwrap_or_default();
        let msg_long = dbc
            .attribute_values_message
            .iter()
            .filter(|a| a.name == "SystemMessageLongSymbol")
            .filter_map(|a| Some((a.message_id, long_symbol(&a.value)?)))
            .collect();
        let sig_long = dbc
            .attribute_values_signal
            .iter()
            .filter(|a| a.name == "SystemSignalLongSymbol")
            .filter_map(|a| Some(((a.message_id, a.signal_name.as_str()), long_symbol(&a.value)?)))
            .collect();
        Self {
            choices,
            value_types,
            msg_comments,
            sig_comments,
            mux_ext,
            msg_attrs,
            defaults,
            e2e_enum,
            msg_long,
            sig_long,
        }
    }

    fn attr(&self, id: MessageId, name: &str) -> Option<&'a AttributeValue> {
        self.msg_attrs.get(&(id, name)).or_else(|| self.defaults.get(name)).copied()
    }
}

fn numeric(v: NumericValue) -> f64 {
    match v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

fn attr_number(v: &AttributeValue) -> Option<f64> {
    match v {
        AttributeValue::Uint(u) => Some(*u as f64),
        AttributeValue::Int(i) => Some(*i as f64),
        AttributeValue::Double(d) => Some(*d),
        AttributeValue::String(s) => s.trim().parse().ok(),
    }
}

/// The pieces of one load that every message compile step needs.
struct Ctx<'a> {
    source: &'a str,
    lookups: Lookups<'a>,
    lines: LineIndex<'a>,
    warnings: Vec<Warning>,
}

impl Ctx<'_> {
    fn warn(&mut self, line: Option<usize>, message: String) {
        self.warnings.push(Warning { line, message });
    }
    fn invalid(&self, line: Option<usize>, message: String) -> DbcError {
        DbcError::Invalid { source_name: self.source.to_string(), line, message }
    }
}

fn syntax_error(source: &str, e: can_dbc::DbcError) -> DbcError {
    match e {
        can_dbc::DbcError::Pest(p) => {
            let (line, column) = match p.line_col {
                pest::error::LineColLocation::Pos(lc) => lc,
                pest::error::LineColLocation::Span(lc, _) => lc,
            };
            let text = p.line().trim_end();
            DbcError::Syntax {
                source_name: source.to_string(),
                line,
                column,
                message: format!("{}; the line reads: {text}", p.variant.message()),
            }
        }
        other => DbcError::Invalid {
            source_name: source.to_string(),
            line: None,
            message: format!("DBC not understood: {other}"),
        },
    }
}

/// Parse and compile. See [`Database::from_text`].
pub(crate) fn load(text: &str, source: &str) -> Result<(Database, Vec<Warning>), DbcError> {
    let dbc = Dbc::try_from(text).map_err(|e| syntax_error(source, e))?;
    let mut ctx = Ctx {
        source,
        lookups: Lookups::new(&dbc),
        lines: LineIndex::scan(text),
        warnings: Vec::new(),
    };
    let mut plans: Vec<MessagePlan> = Vec::with_capacity(dbc.messages.len());
    let mut cursor = 0usize;
    let mut seen_ids: HashMap<CanId, (String, Option<usize>)> = HashMap::new();
    let mut seen_parsed: HashMap<MessageId, (u64, Option<usize>)> = HashMap::new();
    for msg in &dbc.messages {
        // Match the can-dbc message to its BO_ line: same order, same name.
        let scanned = ctx.lines.messages[cursor..].iter().position(|m| m.name == msg.name);
        let scanned: Option<MessageLine<'_>> = scanned.map(|p| {
            cursor += p + 1;
            ctx.lines.messages[cursor - 1].clone()
        });
        let line = scanned.as_ref().map(|m| m.line);
        let raw = scanned.as_ref().map_or(u64::from(msg.id.raw()), |m| m.raw_id);
        if let Some((prev_raw, prev_line)) = seen_parsed.insert(msg.id, (raw, line)) {
            if prev_raw != raw {
                let at = prev_line.map(|l| format!(" at line {l}")).unwrap_or_default();
                ctx.warn(
                    line,
                    format!(
                        "message {}: id {raw} and id {prev_raw}{at} look the same to can-dbc, \
                         which truncates ids to 16 bits; their attributes, VAL_ and \
                         SIG_VALTYPE_ lines cannot be told apart",
                        msg.name
                    ),
                );
            }
        }
        let Some(id) = resolve_id(&mut ctx, msg, scanned.as_ref()) else { continue };
        if let Some((other, other_line)) = seen_ids.get(&id) {
            let at = other_line.map(|l| format!(" (line {l})")).unwrap_or_default();
            ctx.warn(
                line,
                format!("message {} reuses id {id} of message {other}{at}; skipped", msg.name),
            );
            continue;
        }
        let plan = compile_message(&mut ctx, msg, id, scanned.as_ref())?;
        seen_ids.insert(id, (plan.name.clone(), line));
        plans.push(plan);
    }
    report_unused_value_tables(&mut ctx, &dbc);
    let warnings = std::mem::take(&mut ctx.warnings);
    let node_long = dbc
        .attribute_values_node
        .iter()
        .filter(|a| a.name == "SystemNodeLongSymbol")
        .filter_map(|a| Some((a.node_name.clone(), long_symbol(&a.value)?.to_string())))
        .collect();
    let mut db = Database::new(source.to_string(), plans);
    db.node_long_names = node_long;
    Ok((db, warnings))
}

/// The id as written, validated (see the module docs). `None`: the message is skipped.
fn resolve_id(
    ctx: &mut Ctx<'_>,
    msg: &can_dbc::Message,
    line: Option<&MessageLine<'_>>,
) -> Option<CanId> {
    let raw = match line {
        Some(l) => l.raw_id,
        None => u64::from(msg.id.raw()),
    };
    let at = line.map(|l| l.line);
    let name = &msg.name;
    if raw & EXTENDED_FLAG != 0 {
        let id = raw & !EXTENDED_FLAG;
        if id > u64::from(MAX_EXTENDED_ID) {
            ctx.warn(
                at,
                format!(
                    "message {name}: id {raw} has bits above the 29-bit extended range set \
                     (a pseudo-message such as VECTOR__INDEPENDENT_SIG_MSG); skipped"
                ),
            );
            return None;
        }
        return CanId::extended(id as u32).ok();
    }
    if raw <= u64::from(MAX_STANDARD_ID) {
        return CanId::standard(raw as u32).ok();
    }
    if raw <= u64::from(MAX_EXTENDED_ID) {
        ctx.warn(
            at,
            format!(
                "message {name}: id 0x{raw:X} exceeds 11 bits but lacks the extended flag \
                 (0x80000000); taken as the extended id 0x{raw:X}"
            ),
        );
        return CanId::extended(raw as u32).ok();
    }
    ctx.warn(
        at,
        format!(
            "message {name}: id 0x{raw:X} fits neither an 11-bit standard nor a 29-bit extended \
             CAN id; skipped"
        ),
    );
    None
}

fn compile_message(
    ctx: &mut Ctx<'_>,
    msg: &can_dbc::Message,
    id: CanId,
    scanned: Option<&MessageLine<'_>>,
) -> Result<MessagePlan, DbcError> {
    let line = scanned.map(|m| m.line);
    let name = &msg.name;
    if msg.size > MAX_DATA_LEN as u64 {
        return Err(ctx.invalid(
            line,
            format!("message {name}: length {} bytes exceeds the 64 bytes of CAN FD", msg.size),
        ));
    }
    let length = msg.size as usize;
    if msg.signals.len() > MAX_SIGNALS {
        return Err(ctx.invalid(
            line,
            format!(
                "message {name}: {} signals exceed the supported {MAX_SIGNALS} per message",
                msg.signals.len()
            ),
        ));
    }
    warn_repeated_signal_names(ctx, msg, scanned);
    let mut signals = Vec::with_capacity(msg.signals.len());
    // Indices into msg.signals of the signals kept, for the mux resolution below.
    let mut kept = Vec::with_capacity(msg.signals.len());
    for (k, s) in msg.signals.iter().enumerate() {
        let sline = scanned.and_then(|m| m.signal_line(&s.name)).or(line);
        if let Some(plan) = compile_signal(ctx, msg, s, sline, length)? {
            signals.push(plan);
            kept.push(k);
        }
    }
    let mux_order = resolve_mux(ctx, msg, &kept, &mut signals, scanned)?;
    let cycle_time_ms = ctx
        .lookups
        .attr(msg.id, "GenMsgCycleTime")
        .and_then(attr_number)
        .filter(|&v| v > 0.0 && v <= f64::from(u32::MAX))
        .map(|v| v.round() as u32);
    let e2e = resolve_e2e(ctx, msg, length, scanned)?;
    let bytes_needed = signals.iter().map(|s| usize::from(s.bytes_needed)).max().unwrap_or(0);
    let words = crate::codec::dbc::word::disjoint_fields(&signals, length);
    Ok(MessagePlan {
        long_name: ctx.lookups.msg_long.get(&msg.id).map(|s| s.to_string()),
        name: name.clone(),
        id,
        length,
        cycle_time_ms,
        e2e,
        transmitter: msg.transmitter.clone(),
        comment: ctx.lookups.msg_comments.get(&msg.id).map(|c| c.to_string()),
        line,
        signals,
        bytes_needed,
        mux_order,
        words,
    })
}

/// A signal name may occur once per message (cantools refuses such a file in its default
/// strict mode); warn at every repeat, naming its line and the first's. Both are kept.
fn warn_repeated_signal_names(
    ctx: &mut Ctx<'_>,
    msg: &can_dbc::Message,
    scanned: Option<&MessageLine<'_>>,
) {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for s in &msg.signals {
        let count = seen.entry(&s.name).or_insert(0);
        *count += 1;
        if *count == 1 {
            continue;
        }
        // The k-th SG_ line of that name is the k-th signal of that name.
        let line_of = |k: usize| {
            scanned
                .and_then(|m| m.signals.iter().filter(|(n, _)| *n == s.name).nth(k))
                .map(|(_, l)| *l)
        };
        let first = line_of(0).map(|l| format!(" (first at line {l})")).unwrap_or_default();
        ctx.warn(
            line_of(*count - 1).or(scanned.map(|m| m.line)),
            format!(
                "message {}: signal {} is defined again{first}; names must be unique \
                 in a message: both are decoded, a lookup by name finds the first",
                msg.name, s.name
            ),
        );
    }
}

fn compile_signal(
    ctx: &mut Ctx<'_>,
    msg: &can_dbc::Message,
    s: &can_dbc::Signal,
    line: Option<usize>,
    length: usize,
) -> Result<Option<SignalPlan>, DbcError> {
    let what = format!("signal {} of message {}", s.name, msg.name);
    if s.size == 0 || s.size > 64 {
        return Err(ctx.invalid(line, format!("{what}: width {} bits, expected 1 to 64", s.size)));
    }
    let size = s.size as u8;
    let order = match s.byte_order {
        can_dbc::ByteOrder::LittleEndian => ByteOrder::Intel,
        can_dbc::ByteOrder::BigEndian => ByteOrder::Motorola,
    };
    let (layout, bytes_needed) = match Layout::compile(s.start_bit, size, order) {
        Ok(v) => v,
        Err(e) => {
            ctx.warn(
                line,
                format!(
                    "{what}: start bit {} with {} bits needs {} bytes, beyond any CAN FD payload \
                     (64); signal skipped",
                    s.start_bit, s.size, e.bytes_needed
                ),
            );
            return Ok(None);
        }
    };
    if bytes_needed > length {
        ctx.warn(
            line,
            format!(
                "{what}: needs {bytes_needed} bytes but the message is {length} bytes long; it is \
                 decoded only from frames that long, and encoding leaves it out"
            ),
        );
    }
    let vt_line = ctx.lines.value_types.get(&(u64::from(msg.id.raw()), s.name.as_str())).copied();
    let value_type = match ctx.lookups.value_types.get(&(msg.id, s.name.as_str())) {
        Some(SignalExtendedValueType::IEEEfloat32Bit) => {
            if size != 32 {
                return Err(ctx.invalid(
                    vt_line.or(line),
                    format!(
                        "{what}: SIG_VALTYPE_ 1 (float32) needs 32 bits, the signal has {size}"
                    ),
                ));
            }
            ValueType::Float32
        }
        Some(SignalExtendedValueType::IEEEdouble64bit) => {
            if size != 64 {
                return Err(ctx.invalid(
                    vt_line.or(line),
                    format!(
                        "{what}: SIG_VALTYPE_ 2 (float64) needs 64 bits, the signal has {size}"
                    ),
                ));
            }
            ValueType::Float64
        }
        _ => match s.value_type {
            can_dbc::ValueType::Signed => ValueType::Signed,
            can_dbc::ValueType::Unsigned => ValueType::Unsigned,
        },
    };
    if !s.factor.is_finite() || !s.offset.is_finite() || s.factor == 0.0 {
        return Err(ctx.invalid(
            line,
            format!(
                "{what}: factor {} and offset {} must be finite, factor non-zero",
                s.factor, s.offset
            ),
        ));
    }
    let mut choices: Vec<(i64, String)> = ctx
        .lookups
        .choices
        .get(&(msg.id, s.name.as_str()))
        .map(|v| v.iter().map(|d| (d.id, d.description.clone())).collect())
        .unwrap_or_default();
    choices.sort_by_key(|(k, _)| *k);
    choices.dedup_by_key(|(k, _)| *k);
    Ok(Some(SignalPlan {
        long_name: ctx.lookups.sig_long.get(&(msg.id, s.name.as_str())).map(|l| Arc::from(*l)),
        name: Arc::from(s.name.as_str()),
        unit: s.unit.clone(),
        start_bit: s.start_bit as u16,
        size,
        byte_order: order,
        value_type,
        factor: s.factor,
        offset: s.offset,
        min: numeric(s.min),
        max: numeric(s.max),
        choices,
        comment: ctx.lookups.sig_comments.get(&(msg.id, s.name.as_str())).map(|c| c.to_string()),
        line,
        is_multiplexor: false,
        mux: None,
        layout,
        mask: if size == 64 { u64::MAX } else { (1u64 << size) - 1 },
        bytes_needed: bytes_needed as u8,
    }))
}

/// Fill in `mux` / `is_multiplexor` and return the evaluation order (empty: no multiplexing).
fn resolve_mux(
    ctx: &mut Ctx<'_>,
    msg: &can_dbc::Message,
    kept: &[usize],
    signals: &mut [SignalPlan],
    scanned: Option<&MessageLine<'_>>,
) -> Result<Vec<u16>, DbcError> {
    let indicator = |i: usize| msg.signals[kept[i]].multiplexer_indicator;
    let index_of = |name: &str| signals.iter().position(|s| &*s.name == name);
    let line_of =
        |name: &str| scanned.and_then(|m| m.signal_line(name)).or(scanned.map(|m| m.line));
    let multiplexors: Vec<usize> = (0..signals.len())
        .filter(|&i| {
            matches!(
                indicator(i),
                MultiplexIndicator::Multiplexor
                    | MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
            )
        })
        .collect();
    let ext: Vec<&can_dbc::ExtendedMultiplex> =
        ctx.lookups.mux_ext.get(&msg.id).cloned().unwrap_or_default();
    let mut conditions: Vec<Option<MuxCondition>> = vec![None; signals.len()];
    let mut warned_selectors: Vec<usize> = Vec::new();
    let mut any = false;
    for (i, cond) in conditions.iter_mut().enumerate() {
        let n = match indicator(i) {
            MultiplexIndicator::MultiplexedSignal(n)
            | MultiplexIndicator::MultiplexorAndMultiplexedSignal(n) => n,
            _ => continue,
        };
        let name = signals[i].name.clone();
        if multiplexors.len() == 1 {
            let sel = multiplexors[0];
            if sel == i {
                continue;
            }
            let mut ranges = vec![(n, n)];
            let sel_name = &signals[sel].name;
            for e in ext
                .iter()
                .filter(|e| e.signal_name == *name && e.multiplexor_signal_name == **sel_name)
            {
                ranges.extend(e.mappings.iter().map(|m| (m.min_value, m.max_value)));
            }
            *cond = Some(MuxCondition { selector: sel, ranges });
            any = true;
        } else {
            let entries: Vec<_> = ext.iter().filter(|e| e.signal_name == *name).collect();
            let Some(first) = entries.first() else {
                ctx.warnings.push(Warning {
                    line: line_of(&name),
                    message: format!(
                        "signal {name} of message {} is marked m{n} but the message has {} \
                         multiplexors and no SG_MUL_VAL_ line names its selector; decoded as \
                         always present (as cantools does)",
                        msg.name,
                        multiplexors.len()
                    ),
                });
                continue;
            };
            let Some(sel) = index_of(&first.multiplexor_signal_name) else {
                let l = ctx.lines.mux_values.get(&(u64::from(msg.id.raw()), &*name)).copied();
                return Err(ctx.invalid(
                    l.or(line_of(&name)),
                    format!(
                        "SG_MUL_VAL_ for signal {name} of message {}: selector {} is not a signal \
                         of the message",
                        msg.name, first.multiplexor_signal_name
                    ),
                ));
            };
            if !multiplexors.contains(&sel) && !warned_selectors.contains(&sel) {
                warned_selectors.push(sel);
                let l = ctx.lines.mux_values.get(&(u64::from(msg.id.raw()), &*name)).copied();
                ctx.warnings.push(Warning {
                    line: signals[sel].line.or(l),
                    message: format!(
                        "signal {} of message {} is not marked as a multiplexor (M), but \
                         SG_MUL_VAL_ lines select signals with it; taken as a multiplexor \
                         (cantools never decodes the signals it selects)",
                        signals[sel].name, msg.name
                    ),
                });
            }
            let ranges = entries
                .iter()
                .filter(|e| e.multiplexor_signal_name == first.multiplexor_signal_name)
                .flat_map(|e| e.mappings.iter().map(|m| (m.min_value, m.max_value)))
                .collect();
            *cond = Some(MuxCondition { selector: sel, ranges });
            any = true;
        }
    }
    if !any {
        return Ok(Vec::new());
    }
    for (i, cond) in conditions.into_iter().enumerate() {
        if let Some(c) = &cond {
            let sel = &signals[c.selector];
            if sel.is_float() {
                return Err(ctx.invalid(
                    sel.line,
                    format!("multiplexor {} of message {} is a float signal", sel.name, msg.name),
                ));
            }
            signals[c.selector].is_multiplexor = true;
        }
        signals[i].mux = cond;
    }
    // Order: selectors before the signals they select (depth-first); a cycle is an error.
    let n = signals.len();
    let mut state = vec![0u8; n]; // 0 new, 1 on the stack, 2 done
    let mut order = Vec::with_capacity(n);
    for start in 0..n {
        let mut chain = Vec::new();
        let mut cur = Some(start);
        while let Some(i) = cur {
            if state[i] == 2 {
                break;
            }
            if state[i] == 1 {
                return Err(ctx.invalid(
                    signals[i].line,
                    format!(
                        "message {}: multiplexing of signal {} is circular",
                        msg.name, signals[i].name
                    ),
                ));
            }
            state[i] = 1;
            chain.push(i);
            cur = signals[i].mux.as_ref().map(|c| c.selector);
        }
        for &i in chain.iter().rev() {
            state[i] = 2;
            // n ≤ MAX_SIGNALS = 512, so the index fits u16.
            order.push(i as u16);
        }
    }
    Ok(order)
}

fn resolve_e2e(
    ctx: &mut Ctx<'_>,
    msg: &can_dbc::Message,
    length: usize,
    scanned: Option<&MessageLine<'_>>,
) -> Result<Option<E2eSpec>, DbcError> {
    let raw_id = scanned.map(|m| m.raw_id).unwrap_or(u64::from(msg.id.raw()));
    let attr_line = |ctx: &Ctx<'_>, a: &str| {
        ctx.lines.message_attributes.get(&(raw_id, a)).copied().or(scanned.map(|m| m.line))
    };
    let Some(value) = ctx.lookups.attr(msg.id, "E2EProfile") else { return Ok(None) };
    let name: Option<&str> = match value {
        AttributeValue::String(s) => Some(s.as_str()),
        v => attr_number(v).and_then(|i| ctx.lookups.e2e_enum.get(i as usize).copied()),
    };
    let line = attr_line(ctx, "E2EProfile");
    let Some(name) = name else {
        return Err(ctx.invalid(
            line,
            format!(
                "message {}: E2EProfile {value:?} is not one of the ENUM values {:?}",
                msg.name, ctx.lookups.e2e_enum
            ),
        ));
    };
    if name == "None" {
        return Ok(None);
    }
    let Some(profile) = Profile::from_name(name) else {
        return Err(ctx.invalid(
            line,
            format!(
                "message {}: E2EProfile \"{name}\" is not supported (expected None, P01, P02, P05 \
                 or P11)",
                msg.name
            ),
        ));
    };
    let id_line = attr_line(ctx, "E2EDataID");
    let data_id = ctx
        .lookups
        .attr(msg.id, "E2EDataID")
        .and_then(attr_number)
        .filter(|&v| v >= 0.0 && v <= f64::from(u16::MAX) && v.fract() == 0.0);
    let Some(data_id) = data_id else {
        return Err(ctx.invalid(
            id_line,
            format!(
                "message {}: E2E profile {name} needs an integer E2EDataID 0..=65535",
                msg.name
            ),
        ));
    };
    let spec = E2eSpec::new(profile, data_id as u16)
        .and_then(|s| s.check_len(length).map(|()| s))
        .map_err(|e| ctx.invalid(id_line, format!("message {}: {e}", msg.name)))?;
    Ok(Some(spec))
}

/// cantools rejects VAL_ lines for signals that do not exist; we warn and name the line.
fn report_unused_value_tables(ctx: &mut Ctx<'_>, dbc: &Dbc) {
    let mut known: HashMap<MessageId, &can_dbc::Message> = HashMap::new();
    for m in &dbc.messages {
        known.entry(m.id).or_insert(m);
    }
    for vd in &dbc.value_descriptions {
        let ValueDescription::Signal { message_id, name, .. } = vd else { continue };
        let exists =
            known.get(message_id).is_some_and(|m| m.signals.iter().any(|s| &s.name == name));
        if !exists {
            let line = ctx
                .lines
                .value_tables
                .iter()
                .find(|((id, s), _)| {
                    *s == name.as_str()
                        && u32::try_from(*id).ok().and_then(|i| MessageId::try_from(i).ok())
                            == Some(*message_id)
                })
                .map(|(_, l)| *l);
            ctx.warn(
                line,
                format!(
                    "VAL_ for signal {name} of message id {}: no such signal; ignored",
                    message_id.raw()
                ),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::codec::dbc::Database;

    #[test]
    fn a_repeated_signal_name_warns_with_both_lines() {
        let text = "BO_ 256 M: 8 ECU\n SG_ A : 0|8@1+ (1,0) [0|255] \"\" ECU\n \
                    SG_ B : 8|8@1+ (1,0) [0|255] \"\" ECU\n SG_ A : 16|8@1+ (1,0) [0|255] \"\" ECU\n";
        let (db, warnings) = Database::from_text(text, "dup.dbc").unwrap();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert_eq!(warnings[0].line, Some(4));
        assert!(warnings[0].message.contains("signal A is defined again (first at line 2)"));
        assert_eq!(db.message_by_name("M").unwrap().signal_count(), 3);
    }
}
