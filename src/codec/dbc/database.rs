//! The compiled database: every message plan, and lookups by id (hot path) and by name.

use std::collections::HashMap;

use crate::codec::dbc::error::{DbcError, Warning};
use crate::codec::dbc::plan::MessagePlan;
use crate::codec::frame::{CanId, MAX_STANDARD_ID};

const NONE: u32 = u32::MAX;

/// All messages of one DBC file, compiled.
///
/// Lookup by id is a direct table index for standard ids and a binary search for extended
/// ones: no hashing, no string comparison per frame.
#[derive(Debug, Clone)]
pub struct Database {
    source_name: String,
    messages: Vec<MessagePlan>,
    /// Standard id → index into `messages`, `NONE` if absent.
    standard: Vec<u32>,
    /// (extended id, index), sorted by id.
    extended: Vec<(u32, u32)>,
    by_name: HashMap<String, usize>,
    /// (node, `SystemNodeLongSymbol`) pairs, in DBC order.
    pub(crate) node_long_names: Vec<(String, String)>,
}

impl Database {
    /// Parse DBC text and compile every message.
    ///
    /// `source_name` (usually the file name) is used in error messages. Tolerated oddities —
    /// ids written without the extended flag, signals beyond the message length, `VAL_` lines
    /// for unknown signals, skipped messages — come back as warnings with their line; anything
    /// that cannot be compiled faithfully is a [`DbcError`] naming the line.
    pub fn from_text(text: &str, source_name: &str) -> Result<(Self, Vec<Warning>), DbcError> {
        crate::codec::dbc::load::load(text, source_name)
    }

    /// Like [`Database::from_text`] for raw file bytes: UTF-8, or else Windows-1252 (which many
    /// DBC editors write), with a warning.
    pub fn from_bytes(bytes: &[u8], source_name: &str) -> Result<(Self, Vec<Warning>), DbcError> {
        match std::str::from_utf8(bytes) {
            Ok(text) => Self::from_text(text, source_name),
            Err(_) => {
                let text = can_dbc::decode_cp1252(bytes).ok_or_else(|| DbcError::Invalid {
                    source_name: source_name.to_string(),
                    line: None,
                    message: "the file is neither UTF-8 nor Windows-1252 text".to_string(),
                })?;
                let (db, mut w) = Self::from_text(&text, source_name)?;
                w.insert(
                    0,
                    Warning { line: None, message: "not UTF-8; read as Windows-1252".to_string() },
                );
                Ok((db, w))
            }
        }
    }

    pub(crate) fn new(source_name: String, messages: Vec<MessagePlan>) -> Self {
        let mut standard = vec![NONE; MAX_STANDARD_ID as usize + 1];
        let mut extended = Vec::new();
        let mut by_name = HashMap::with_capacity(messages.len());
        for (i, m) in messages.iter().enumerate() {
            // At most one message per id (the loader skips duplicates); the count of messages
            // fits u32 because each has a distinct 29-bit id.
            if m.id.is_extended() {
                extended.push((m.id.raw(), i as u32));
            } else {
                standard[m.id.raw() as usize] = i as u32;
            }
            by_name.entry(m.name.clone()).or_insert(i);
        }
        extended.sort_unstable();
        Self { source_name, messages, standard, extended, by_name, node_long_names: Vec::new() }
    }

    /// The name given at load.
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// All messages, in DBC order.
    pub fn messages(&self) -> &[MessagePlan] {
        &self.messages
    }

    /// Index of the message with this id (for callers that keep per-message state in arrays).
    #[inline]
    pub fn index_of_id(&self, id: CanId) -> Option<usize> {
        let i = if id.is_extended() {
            let raw = id.raw();
            let pos = self.extended.binary_search_by_key(&raw, |&(k, _)| k).ok()?;
            self.extended[pos].1
        } else {
            *self.standard.get(id.raw() as usize)?
        };
        (i != NONE).then_some(i as usize)
    }

    /// The message with this id.
    #[inline]
    pub fn message_by_id(&self, id: CanId) -> Option<&MessagePlan> {
        self.index_of_id(id).map(|i| &self.messages[i])
    }

    /// The full name of a node (`BU_`): its `SystemNodeLongSymbol`, else `node` itself.
    pub fn node_long_name<'a>(&'a self, node: &'a str) -> &'a str {
        self.node_long_names.iter().find(|(n, _)| n == node).map_or(node, |(_, l)| l.as_str())
    }

    /// The message with this name (resolve once; this hashes the name).
    pub fn message_by_name(&self, name: &str) -> Option<&MessagePlan> {
        self.by_name.get(name).map(|&i| &self.messages[i])
    }
}
