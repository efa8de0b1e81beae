//! ASAM MDF 4 bus logging (`.mf4`): the CAN frames of `CAN_DataFrame`, `CAN_RemoteFrame` and
//! `CAN_ErrorFrame` channel groups.
//!
//! # Layout (ASAM MDF 4.1/4.2, as asammdf 8.8 writes and reads it)
//!
//! Every block starts with `id[4] ("##XX") reserved[4] u64 length u64 link_count`, then
//! `link_count` u64 links (absolute file offsets, 0 = none), then its data. All little-endian.
//!
//! ```text
//! ID  @0   "MDF     " (or "UnFinMF " for an unfinalized file)  "4.10    " … u16 version @28
//! HD  @64  links: first DG, FH, CH, AT, EV, comment; data: u64 start_time_ns (UTC, or local
//!          time if time_flags bit 0), i16 tz offset min, i16 dst offset min, u8 time_flags …
//! DG       links: next DG, first CG, data (DT/DZ/DL/HL), comment; data: u8 record id size
//!          (0 = sorted: one CG, records back to back; 1/2/4/8 = unsorted: each record starts
//!          with its CG's record id)
//! CG       links: next CG, first CN, acq name, acq source, first SR, comment; data: u64
//!          record id, u64 cycle count, u16 flags (bit 0 VLSD, bit 1 bus event), u16 path
//!          separator, 4 reserved, u32 data bytes, u32 invalidation bytes. A VLSD CG's records
//!          (unsorted files) are `u32 length, bytes`.
//! CN       links: next CN, composition (first member of a structure, or a CA), name TX,
//!          source, conversion CC, data (VLSD: SD/DL/DZ/HL, or the VLSD CG), unit, comment;
//!          data: u8 type (0 fixed, 1 VLSD, 2 master, 3 virtual master …), u8 sync type,
//!          u8 data type (0 uint LE, 1 uint BE, 2 int LE, 3 int BE, 4 float LE, 5 float BE,
//!          10 byte array …), u8 bit offset, u32 byte offset (in the record, after the
//!          record id; members of a structure too), u32 bit count, u32 flags …
//! TX       data: UTF-8 text, zero-terminated.   CC  data: u8 type (0 identity, 1 linear
//!          a + b·x), u8 precision, u16 flags, u16 ref count, u16 value count, 2×f64 range,
//!          values (linear: a, b).
//! DT/SD/RD data: records / VLSD entries (`u32 length, bytes`).
//! DZ       data: 2 bytes original type ("DT", "SD"), u8 zip type (0 deflate, 1 transposed
//!          deflate), 1 reserved, u32 zip parameter (transposed: the record size = columns),
//!          u64 original length, u64 compressed length, then zlib data. Transposed: the
//!          original bytes of `lines = len / cols` records stored column by column
//!          (t[j·lines + i] = orig[i·cols + j]), the remaining `len % cols` bytes as they are.
//! DL       links: next DL, data blocks…; data: u8 flags, 3 reserved, u32 count, …
//! HL       links: first DL; data: u16 flags, u8 zip type, 5 reserved.
//! ```
//!
//! Bus logging (ASAM MDF bus logging standard, as python-can's MF4Writer and CANedge write
//! it): a CG holds a master time channel and a structure channel `CAN_DataFrame` (or
//! `CAN_RemoteFrame`, `CAN_ErrorFrame`) whose members are named `CAN_DataFrame.BusChannel`,
//! `.ID` (29 bits; bit 31 marks extended where there is no `.IDE`), `.IDE`, `.DLC`,
//! `.DataLength`, `.DataBytes` (a byte array in the record, or VLSD), `.Dir` (0 Rx),
//! `.EDL`, `.BRS`, `.ESI`. Members are found by name (the part after the last `.`), under
//! a parent of that name or with that prefix.
//!
//! # Reading
//!
//! The blocks are linked by absolute offsets, and writers put the data before the metadata
//! (asammdf does), so the reader cannot go front to back: [`Mf4Reader::next_step`] returns
//! [`Step::Need`] with the byte range it needs and the caller answers with
//! [`Mf4Reader::provide`] (fewer bytes only at the end of the file). It walks the metadata
//! (visiting each linking block once: a cycle is an error; texts and conversions may be
//! shared), then reads the data of every data
//! group with a CAN channel group in order, merging the groups by time (python-can's reader
//! does the same) — records of one group stay in file order.
//!
//! Times: HD start time (ns since the epoch) + the master channel's value: an `f64`/`f32` of
//! seconds rounded to the nearest nanosecond (written with 9 fraction digits), or an integer
//! through its linear conversion — exact when the conversion is `0 + 10^-k · x` (k = 0…9),
//! else through `f64`. The start is taken as stored (UTC unless the file says local time,
//! which has no zone to convert from).
//!
//! # Memory bound
//!
//! Per data group with CAN frames: a window of at most [`CHUNK`] decoded bytes plus one
//! record (records are at most [`MAX_RECORD`] bytes), plus, while a transposed DZ block is
//! read, its whole original data (at most [`MAX_TRANSPOSED`] bytes: the transposition is
//! undone on the whole block); a VLSD channel group keeps its last [`VLSD_WINDOW`] entries
//! (CAN payloads, ≤ 64 bytes each) for the frames that refer to them. Metadata blocks are
//! read one at a time (at most [`MAX_META_BLOCK`] bytes each); at most [`MAX_BLOCKS`] blocks
//! and [`MAX_GROUPS`] data groups with CAN frames. Nothing is allocated from a length field
//! beyond these bounds: a larger one is an error.

use std::collections::{HashSet, VecDeque};

use crate::codec::frame::{
    is_valid_fd_len, CanId, Frame, FrameFlags, MAX_CLASSIC_LEN, MAX_DATA_LEN,
};
use crate::codec::logs::asc::dlc_to_len;
use crate::codec::logs::inflate::Inflater;
use crate::codec::logs::{
    Direction, Location, LogError, LogErrorKind, LogRecord, ReadStats, Timestamp,
};

/// Decoded data bytes read per request.
pub const CHUNK: usize = 64 * 1024;
/// Largest record (record id excluded) the reader accepts.
pub const MAX_RECORD: usize = 64 * 1024;
/// Largest original size of a transposed DZ block (its compressed size may be at most twice
/// that).
pub const MAX_TRANSPOSED: u64 = 32 * 1024 * 1024;
/// Largest metadata block.
pub const MAX_META_BLOCK: u64 = 1024 * 1024;
/// Most metadata blocks visited.
pub const MAX_BLOCKS: usize = 200_000;
/// Most data groups with CAN frames.
pub const MAX_GROUPS: usize = 256;
/// VLSD entries kept per VLSD channel group.
pub const VLSD_WINDOW: usize = 4096;
/// Longest VLSD entry.
const MAX_VLSD: usize = 64 * 1024;
/// Most channels per channel group.
const MAX_CHANNELS: usize = 1024;

/// What [`Mf4Reader::next_step`] has for the caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// A frame.
    Record(LogRecord),
    /// Call [`Mf4Reader::provide`] with the bytes at `offset..offset + len` of the file (fewer
    /// if the file ends first), then `next_step` again.
    Need {
        /// File offset.
        offset: u64,
        /// Byte count.
        len: usize,
    },
    /// Something malformed; `next_step` goes on where it can.
    Error(LogError),
    /// Nothing more.
    End,
}

#[derive(Debug, Default)]
struct Io {
    want: Option<(u64, usize)>,
    got: Vec<u8>,
    ready: bool,
}

impl Io {
    /// The bytes at `off..off + len` if the caller has provided them; else ask for them.
    fn take(&mut self, off: u64, len: usize) -> Option<&[u8]> {
        if self.ready && self.want == Some((off, len)) {
            self.ready = false;
            self.want = None;
            return Some(&self.got);
        }
        self.ready = false;
        self.want = Some((off, len));
        None
    }
}

fn rd16(b: &[u8], o: usize) -> u16 {
    b.get(o..o + 2).map_or(0, |s| u16::from_le_bytes([s[0], s[1]]))
}
fn rd32(b: &[u8], o: usize) -> u32 {
    b.get(o..o + 4).map_or(0, |s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}
fn rd64(b: &[u8], o: usize) -> u64 {
    b.get(o..o + 8).map_or(0, |s| {
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        u64::from_le_bytes(a)
    })
}

fn err(at: u64, kind: LogErrorKind) -> LogError {
    LogError::new(Location::Byte(at), kind)
}
fn malformed(at: u64, msg: impl Into<String>) -> LogError {
    LogError::malformed(Location::Byte(at), msg)
}

/// A parsed block: its id, links and data section.
#[derive(Debug)]
struct Block {
    id: [u8; 4],
    links: Vec<u64>,
    data: Vec<u8>,
}

impl Block {
    fn link(&self, i: usize) -> u64 {
        self.links.get(i).copied().unwrap_or(0)
    }
}

/// Two-step block fetch (header, then the whole block), resumable across `Need`s.
#[derive(Debug, Default)]
struct Fetch {
    addr: u64,
    len: Option<u64>,
}

impl Fetch {
    /// The block at `addr`, `Ok(None)` while waiting for bytes.
    fn get(&mut self, io: &mut Io, addr: u64, cap: u64) -> Result<Option<Block>, LogError> {
        if self.addr != addr {
            self.addr = addr;
            self.len = None;
        }
        let len = match self.len {
            Some(l) => l,
            None => {
                let Some(h) = io.take(addr, 24) else { return Ok(None) };
                if h.len() < 24 {
                    return Err(err(addr, LogErrorKind::Truncated("a block header")));
                }
                if &h[..2] != b"##" {
                    let found = String::from_utf8_lossy(&h[..4]).into_owned();
                    return Err(err(
                        addr,
                        LogErrorKind::BadMagic { expected: "a block id \"##..\"", found },
                    ));
                }
                let (len, links) = (rd64(h, 8), rd64(h, 16));
                if links > (len.saturating_sub(24)) / 8 || len < 24 {
                    return Err(malformed(
                        addr,
                        format!("block of {len} bytes with {links} links"),
                    ));
                }
                if len > cap {
                    return Err(err(
                        addr,
                        LogErrorKind::TooLarge { what: "a metadata block", size: len, max: cap },
                    ));
                }
                self.len = Some(len);
                len
            }
        };
        let Some(b) = io.take(addr, len as usize) else { return Ok(None) };
        if (b.len() as u64) < len {
            return Err(err(addr, LogErrorKind::Truncated("a block")));
        }
        let nlinks = rd64(b, 16) as usize;
        let mut id = [0u8; 4];
        id.copy_from_slice(&b[..4]);
        let links = (0..nlinks).map(|i| rd64(b, 24 + 8 * i)).collect();
        let data = b[24 + 8 * nlinks..].to_vec();
        self.addr = u64::MAX;
        self.len = None;
        Ok(Some(Block { id, links, data }))
    }
}

// ---------------------------------------------------------------------------------------------
// Metadata

#[derive(Debug, Clone, Copy)]
enum Task {
    Hd,
    Dg(u64),
    Cg { addr: u64, dg: usize },
    Cn { addr: u64, dg: usize, cg: usize, parent: Option<usize>, depth: u8, member: bool },
    Tx { addr: u64, dg: usize, cg: usize, ch: usize },
    Cc { addr: u64, dg: usize, cg: usize, ch: usize },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Conv {
    Identity,
    Linear { a: f64, b: f64 },
    Other(u8),
}

#[derive(Debug, Clone)]
struct ChMeta {
    name: String,
    parent: Option<usize>,
    cn_type: u8,
    dtype: u8,
    bit_off: u8,
    byte_off: u32,
    bits: u32,
    data_link: u64,
    conv: Conv,
    addr: u64,
}

#[derive(Debug)]
struct CgMeta {
    addr: u64,
    record_id: u64,
    flags: u16,
    size: u64,
    channels: Vec<ChMeta>,
}

#[derive(Debug)]
struct DgMeta {
    addr: u64,
    data: u64,
    rec_id_size: u8,
    cgs: Vec<CgMeta>,
}

// ---------------------------------------------------------------------------------------------
// Data streams over DT/DZ/DL/HL trees

#[derive(Debug)]
enum Frag {
    None,
    Raw {
        off: u64,
        left: u64,
    },
    Zip {
        comp_off: u64,
        comp_left: u64,
        org_left: u64,
        transposed: Option<u32>,
        org_len: u64,
        at: u64,
    },
}

enum Fill {
    Ready,
    Pending,
    End,
}

/// A logical byte stream (records, or VLSD entries) over a tree of data blocks.
#[derive(Debug)]
struct Stream {
    links: VecDeque<u64>,
    next_dl: u64,
    opening: Option<u64>,
    /// The block being opened is a DL/HL (read whole through `fetch`).
    opening_list: bool,
    fetch: Fetch,
    frag: Frag,
    win: Vec<u8>,
    pos: usize,
    inflater: Inflater,
    scratch: Vec<u8>,
    /// Stream offset of `win[pos]`.
    offset: u64,
}

impl Stream {
    fn new(root: u64) -> Self {
        let mut links = VecDeque::new();
        if root != 0 {
            links.push_back(root);
        }
        Self {
            links,
            next_dl: 0,
            opening: None,
            opening_list: false,
            fetch: Fetch::default(),
            frag: Frag::None,
            win: Vec::new(),
            pos: 0,
            inflater: Inflater::default(),
            scratch: Vec::new(),
            offset: 0,
        }
    }

    fn avail(&self) -> &[u8] {
        &self.win[self.pos..]
    }

    fn consume(&mut self, n: usize) {
        let n = n.min(self.win.len() - self.pos);
        self.pos += n;
        self.offset += n as u64;
        if self.pos > CHUNK && self.pos * 2 > self.win.len() {
            self.win.drain(..self.pos);
            self.pos = 0;
        }
    }

    /// Make `need` bytes available.
    fn fill(
        &mut self,
        io: &mut Io,
        need: usize,
        visited: &mut HashSet<u64>,
    ) -> Result<Fill, LogError> {
        while self.win.len() - self.pos < need {
            match self.frag {
                Frag::Raw { off, left } if left > 0 => {
                    let n = left.min(CHUNK as u64) as usize;
                    let Some(b) = io.take(off, n) else { return Ok(Fill::Pending) };
                    if b.len() < n {
                        return Err(err(off, LogErrorKind::Truncated("a data block")));
                    }
                    self.win.extend_from_slice(b);
                    self.frag = Frag::Raw { off: off + n as u64, left: left - n as u64 };
                }
                Frag::Zip { comp_off, comp_left, org_left, transposed: None, org_len, at }
                    if org_left > 0 =>
                {
                    if comp_left == 0 {
                        return Err(err(
                            at,
                            LogErrorKind::Inflate("the DZ block ends before its original length"),
                        ));
                    }
                    let n = comp_left.min(CHUNK as u64) as usize;
                    let Some(b) = io.take(comp_off, n) else { return Ok(Fill::Pending) };
                    if b.len() < n {
                        return Err(err(comp_off, LogErrorKind::Truncated("a DZ block")));
                    }
                    if self.scratch.len() != CHUNK {
                        self.scratch = vec![0; CHUNK];
                    }
                    let room = org_left.min(CHUNK as u64) as usize;
                    let p = self
                        .inflater
                        .step(b, &mut self.scratch[..room])
                        .map_err(|c| err(at, LogErrorKind::Inflate(c.msg)))?;
                    if p.consumed == 0 && p.written == 0 {
                        return Err(err(
                            at,
                            LogErrorKind::Inflate("the DZ data ends before its original length"),
                        ));
                    }
                    self.win.extend_from_slice(&self.scratch[..p.written]);
                    let org_left = org_left - p.written as u64;
                    if p.done && org_left > 0 {
                        return Err(err(
                            at,
                            LogErrorKind::Inflate(
                                "the zlib stream is shorter than the DZ original length",
                            ),
                        ));
                    }
                    self.frag = Frag::Zip {
                        comp_off: comp_off + p.consumed as u64,
                        comp_left: comp_left - p.consumed as u64,
                        org_left,
                        transposed: None,
                        org_len,
                        at,
                    };
                }
                Frag::Zip {
                    comp_off,
                    comp_left,
                    org_left,
                    transposed: Some(cols),
                    org_len,
                    at,
                } if org_left > 0 => {
                    let n = usize::try_from(comp_left).unwrap_or(usize::MAX);
                    let Some(b) = io.take(comp_off, n) else { return Ok(Fill::Pending) };
                    if b.len() < n {
                        return Err(err(comp_off, LogErrorKind::Truncated("a DZ block")));
                    }
                    let org = org_len as usize;
                    let mut plain = vec![0u8; org];
                    self.inflater.reset();
                    let p = self
                        .inflater
                        .step(b, &mut plain)
                        .map_err(|c| err(at, LogErrorKind::Inflate(c.msg)))?;
                    if p.written != org {
                        return Err(err(
                            at,
                            LogErrorKind::Inflate(
                                "the zlib stream is shorter than the DZ original length",
                            ),
                        ));
                    }
                    let cols = cols as usize;
                    let lines = org / cols;
                    let start = self.win.len();
                    self.win.resize(start + org, 0);
                    let out = &mut self.win[start..];
                    for i in 0..lines {
                        for j in 0..cols {
                            out[i * cols + j] = plain[j * lines + i];
                        }
                    }
                    out[lines * cols..].copy_from_slice(&plain[lines * cols..]);
                    self.frag = Frag::Zip {
                        comp_off,
                        comp_left: 0,
                        org_left: 0,
                        transposed: Some(cols as u32),
                        org_len,
                        at,
                    };
                }
                _ => match self.open_next(io, visited)? {
                    Fill::Ready => {}
                    other => return Ok(other),
                },
            }
        }
        Ok(Fill::Ready)
    }

    /// Open the next data block of the tree.
    fn open_next(&mut self, io: &mut Io, visited: &mut HashSet<u64>) -> Result<Fill, LogError> {
        let addr = match self.opening {
            Some(a) => a,
            None => match self.links.pop_front() {
                Some(a) => {
                    self.opening = Some(a);
                    a
                }
                None if self.next_dl != 0 => {
                    let a = self.next_dl;
                    self.next_dl = 0;
                    self.opening = Some(a);
                    a
                }
                None => return Ok(Fill::End),
            },
        };
        if self.opening_list {
            return self.open_list(io, addr, visited);
        }
        // Look at the header first: a data block is not read whole here.
        let Some(h) = io.take(addr, 48) else { return Ok(Fill::Pending) };
        if h.len() < 24 {
            return Err(err(addr, LogErrorKind::Truncated("a data block header")));
        }
        let id: [u8; 4] = [h[0], h[1], h[2], h[3]];
        let len = rd64(h, 8);
        let nlinks = rd64(h, 16);
        if len < 24 || nlinks > (len - 24) / 8 {
            return Err(malformed(addr, format!("block of {len} bytes with {nlinks} links")));
        }
        match &id {
            b"##DT" | b"##SD" | b"##RD" | b"##DV" => {
                let skip = 24 + 8 * nlinks;
                self.frag = Frag::Raw { off: addr + skip, left: len - skip };
                self.opening = None;
                if !visited.insert(addr) {
                    return Err(malformed(addr, "a data block is linked twice"));
                }
            }
            b"##DZ" => {
                if h.len() < 48 {
                    return Err(err(addr, LogErrorKind::Truncated("a DZ block header")));
                }
                let zip_type = h[26];
                let param = rd32(h, 28);
                let org_len = rd64(h, 32);
                let comp_len = rd64(h, 40);
                if comp_len > len - 48 {
                    return Err(malformed(
                        addr,
                        format!("DZ block of {len} bytes holds {comp_len} compressed bytes"),
                    ));
                }
                let transposed = match zip_type {
                    0 => None,
                    1 if param > 0 => {
                        if org_len > MAX_TRANSPOSED || comp_len > 2 * MAX_TRANSPOSED {
                            return Err(err(
                                addr,
                                LogErrorKind::TooLarge {
                                    what: "a transposed DZ block",
                                    size: org_len,
                                    max: MAX_TRANSPOSED,
                                },
                            ));
                        }
                        Some(param)
                    }
                    z => {
                        return Err(err(
                            addr,
                            LogErrorKind::Unsupported(format!(
                                "DZ zip type {z} (only deflate and transposed deflate)"
                            )),
                        ))
                    }
                };
                if !visited.insert(addr) {
                    return Err(malformed(addr, "a data block is linked twice"));
                }
                self.inflater.reset();
                self.frag = Frag::Zip {
                    comp_off: addr + 48,
                    comp_left: comp_len,
                    org_left: org_len,
                    transposed,
                    org_len,
                    at: addr,
                };
                self.opening = None;
            }
            b"##DL" | b"##HL" => {
                self.opening_list = true;
                return self.open_list(io, addr, visited);
            }
            _ => {
                let found = String::from_utf8_lossy(&id).into_owned();
                return Err(err(
                    addr,
                    LogErrorKind::BadMagic { expected: "a data block (DT, SD, DZ, DL, HL)", found },
                ));
            }
        }
        Ok(Fill::Ready)
    }

    /// Read a DL or HL block whole and queue the blocks it lists.
    fn open_list(
        &mut self,
        io: &mut Io,
        addr: u64,
        visited: &mut HashSet<u64>,
    ) -> Result<Fill, LogError> {
        let Some(b) = self.fetch.get(io, addr, MAX_META_BLOCK)? else { return Ok(Fill::Pending) };
        self.opening = None;
        self.opening_list = false;
        if !visited.insert(addr) {
            return Err(malformed(addr, "a data list is linked twice"));
        }
        if &b.id == b"##HL" {
            self.links.push_front(b.link(0));
        } else {
            self.next_dl = b.link(0);
            for &l in b.links.iter().skip(1).rev() {
                if l != 0 {
                    self.links.push_front(l);
                }
            }
        }
        Ok(Fill::Ready)
    }
}

// ---------------------------------------------------------------------------------------------
// Per channel group decoding

#[derive(Debug, Clone, Copy)]
struct Field {
    byte_off: usize,
    bit_off: u8,
    bits: u32,
    signed: bool,
}

impl Field {
    fn read(&self, rec: &[u8]) -> Option<u64> {
        let nbytes = (usize::from(self.bit_off) + self.bits as usize).div_ceil(8);
        let b = rec.get(self.byte_off..self.byte_off + nbytes)?;
        let mut v = 0u128;
        for (i, &x) in b.iter().enumerate() {
            v |= u128::from(x) << (8 * i);
        }
        v >>= self.bit_off;
        let mask = if self.bits >= 64 { u64::MAX } else { (1u64 << self.bits) - 1 };
        let mut r = (v as u64) & mask;
        if self.signed && self.bits < 64 && self.bits > 0 && r >> (self.bits - 1) & 1 == 1 {
            r |= !mask;
        }
        Some(r)
    }
}

#[derive(Debug, Clone, Copy)]
enum TimeField {
    F64(usize),
    F32(usize),
    Int { f: Field, conv: Conv },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Data,
    Remote,
    Error,
}

#[derive(Debug, Clone, Copy)]
enum Payload {
    None,
    Fixed {
        off: usize,
        len: usize,
    },
    /// Offset into a VLSD CG of the same data group (its index in the cursor).
    VlsdCg(usize),
    /// Offset into the signal data stream of this CG.
    VlsdSd,
}

#[derive(Debug)]
struct CanPlan {
    kind: Kind,
    time: TimeField,
    bus: Option<Field>,
    id: Option<Field>,
    ide: Option<Field>,
    dlc: Option<Field>,
    dlen: Option<Field>,
    payload: Payload,
    payload_off: Option<Field>,
    dir: Option<Field>,
    edl: Option<Field>,
    brs: Option<Field>,
    esi: Option<Field>,
    sd: Option<Stream>,
}

#[derive(Debug)]
struct CgRun {
    addr: u64,
    record_id: u64,
    size: usize,
    vlsd: bool,
    can: Option<CanPlan>,
    ring: VecDeque<(u64, u8, [u8; MAX_DATA_LEN])>,
    vlsd_pos: u64,
    index: u64,
}

#[derive(Debug)]
struct Cursor {
    stream: Stream,
    rec_id_size: usize,
    cgs: Vec<CgRun>,
    head: Option<LogRecord>,
    done: bool,
    dg_addr: u64,
}

enum Adv {
    Record(LogRecord),
    Skipped,
    Pending,
    End,
}

impl Cursor {
    /// The next record of the data group. An error of the data stream itself (a cut or
    /// corrupt block) ends the group; a bad record is skipped.
    fn advance(
        &mut self,
        io: &mut Io,
        start_ns: i128,
        visited: &mut HashSet<u64>,
    ) -> Result<Adv, LogError> {
        let before = (self.stream.offset, self.cgs.iter().map(|c| c.index).sum::<u64>());
        let r = self.advance_inner(io, start_ns, visited);
        if r.is_err()
            && before == (self.stream.offset, self.cgs.iter().map(|c| c.index).sum::<u64>())
        {
            // Nothing was consumed: going on would report the same error forever.
            self.done = true;
        }
        r
    }

    fn advance_inner(
        &mut self,
        io: &mut Io,
        start_ns: i128,
        visited: &mut HashSet<u64>,
    ) -> Result<Adv, LogError> {
        let idn = self.rec_id_size;
        match self.stream.fill(io, idn.max(1), visited)? {
            Fill::Ready => {}
            Fill::Pending => return Ok(Adv::Pending),
            Fill::End => {
                let left = self.stream.avail().len();
                if left > 0 {
                    self.stream.consume(left);
                    return Err(malformed(
                        self.dg_addr,
                        format!("{left} bytes after the last whole record of the data group"),
                    ));
                }
                return Ok(Adv::End);
            }
        }
        let ci = if idn == 0 {
            0
        } else {
            let a = self.stream.avail();
            let mut id = 0u64;
            for (i, &b) in a[..idn].iter().enumerate() {
                id |= u64::from(b) << (8 * i);
            }
            match self.cgs.iter().position(|c| c.record_id == id) {
                Some(i) => i,
                None => {
                    self.done = true;
                    return Err(malformed(self.dg_addr, format!("record id {id} names no channel group of the data group at stream offset {}", self.stream.offset)));
                }
            }
        };
        if self.cgs[ci].vlsd {
            let Some(len) = self.peek_u32(io, idn, visited)? else { return Ok(Adv::Pending) };
            let len = len as usize;
            if len > MAX_VLSD {
                self.done = true;
                return Err(err(
                    self.cgs[ci].addr,
                    LogErrorKind::TooLarge {
                        what: "a VLSD entry",
                        size: len as u64,
                        max: MAX_VLSD as u64,
                    },
                ));
            }
            match self.stream.fill(io, idn + 4 + len, visited)? {
                Fill::Ready => {}
                Fill::Pending => return Ok(Adv::Pending),
                Fill::End => return Err(self.cut(ci)),
            }
            let a = self.stream.avail();
            let mut e = [0u8; MAX_DATA_LEN];
            let n = len.min(MAX_DATA_LEN);
            e[..n].copy_from_slice(&a[idn + 4..idn + 4 + n]);
            let cg = &mut self.cgs[ci];
            if cg.ring.len() == VLSD_WINDOW {
                cg.ring.pop_front();
            }
            cg.ring.push_back((cg.vlsd_pos, n as u8, e));
            cg.vlsd_pos += 4 + len as u64;
            self.stream.consume(idn + 4 + len);
            return Ok(Adv::Skipped);
        }
        let size = self.cgs[ci].size;
        match self.stream.fill(io, idn + size, visited)? {
            Fill::Ready => {}
            Fill::Pending => return Ok(Adv::Pending),
            Fill::End => return Err(self.cut(ci)),
        }
        if self.cgs[ci].can.is_none() {
            self.stream.consume(idn + size);
            return Ok(Adv::Skipped);
        }
        let rec = &self.stream.win[self.stream.pos + idn..self.stream.pos + idn + size];
        // The payload of a VLSD channel.
        let mut vlsd = [0u8; MAX_DATA_LEN];
        let mut vlsd_len = None;
        let plan = self.cgs[ci].can.as_ref().expect("checked above");
        match plan.payload {
            Payload::VlsdCg(j) => {
                let off = plan.payload_off.and_then(|f| f.read(rec)).unwrap_or(u64::MAX);
                match self.cgs[j].ring.iter().find(|e| e.0 == off) {
                    Some(&(_, n, e)) => {
                        vlsd = e;
                        vlsd_len = Some(usize::from(n));
                    }
                    None => {
                        let at = self.cgs[ci].addr;
                        self.stream.consume(idn + size);
                        self.cgs[ci].index += 1;
                        return Err(malformed(at, format!("a frame's VLSD data at offset {off} is not among the last {VLSD_WINDOW} entries read")));
                    }
                }
            }
            Payload::VlsdSd => {
                let off = plan.payload_off.and_then(|f| f.read(rec)).unwrap_or(u64::MAX);
                let cg_addr = self.cgs[ci].addr;
                let plan = self.cgs[ci].can.as_mut().expect("checked above");
                match read_sd(plan, io, off, &mut vlsd, visited, cg_addr) {
                    Ok(Some(n)) => vlsd_len = Some(n),
                    Ok(None) => return Ok(Adv::Pending),
                    Err(e) => {
                        self.stream.consume(idn + size);
                        return Err(e);
                    }
                }
            }
            _ => {}
        }
        let rec = &self.stream.win[self.stream.pos + idn..self.stream.pos + idn + size];
        let plan = self.cgs[ci].can.as_ref().expect("checked above");
        let r = decode(plan, rec, start_ns, vlsd_len.map(|n| &vlsd[..n]));
        let at = self.cgs[ci].addr;
        let index = self.cgs[ci].index;
        self.cgs[ci].index += 1;
        self.stream.consume(idn + size);
        match r {
            Ok(rec) => Ok(Adv::Record(rec)),
            Err(kind) => Err(LogError::new(
                Location::Byte(at),
                LogErrorKind::Malformed(format!("record {index} of the channel group: {kind}")),
            )),
        }
    }

    fn peek_u32(
        &mut self,
        io: &mut Io,
        at: usize,
        visited: &mut HashSet<u64>,
    ) -> Result<Option<u32>, LogError> {
        match self.stream.fill(io, at + 4, visited)? {
            Fill::Ready => Ok(Some(rd32(self.stream.avail(), at))),
            Fill::Pending => Ok(None),
            Fill::End => Err(malformed(self.dg_addr, "the data ends inside a VLSD record")),
        }
    }

    fn cut(&mut self, ci: usize) -> LogError {
        let left = self.stream.avail().len();
        self.stream.consume(left);
        self.done = true;
        err(
            self.cgs[ci].addr,
            LogErrorKind::Truncated("a record (the data group's data ends inside it)"),
        )
    }
}

/// The VLSD entry at stream offset `off` of a CG's signal data, into `out` (≤ 64 bytes kept).
fn read_sd(
    plan: &mut CanPlan,
    io: &mut Io,
    off: u64,
    out: &mut [u8; MAX_DATA_LEN],
    visited: &mut HashSet<u64>,
    cg_addr: u64,
) -> Result<Option<usize>, LogError> {
    let Some(sd) = plan.sd.as_mut() else {
        return Err(malformed(cg_addr, "a VLSD channel without signal data"));
    };
    if off < sd.offset {
        return Err(malformed(
            cg_addr,
            format!("VLSD offset {off} goes backwards (at {})", sd.offset),
        ));
    }
    while sd.offset < off {
        let gap = usize::try_from(off - sd.offset).unwrap_or(usize::MAX).min(CHUNK);
        match sd.fill(io, gap, visited)? {
            Fill::Ready => sd.consume(gap),
            Fill::Pending => return Ok(None),
            Fill::End => {
                return Err(malformed(
                    cg_addr,
                    format!("VLSD offset {off} is past the end of the signal data"),
                ))
            }
        }
    }
    match sd.fill(io, 4, visited)? {
        Fill::Ready => {}
        Fill::Pending => return Ok(None),
        Fill::End => return Err(malformed(cg_addr, "the signal data ends inside an entry")),
    }
    let len = rd32(sd.avail(), 0) as usize;
    if len > MAX_VLSD {
        return Err(err(
            cg_addr,
            LogErrorKind::TooLarge { what: "a VLSD entry", size: len as u64, max: MAX_VLSD as u64 },
        ));
    }
    match sd.fill(io, 4 + len, visited)? {
        Fill::Ready => {}
        Fill::Pending => return Ok(None),
        Fill::End => return Err(malformed(cg_addr, "the signal data ends inside an entry")),
    }
    let n = len.min(MAX_DATA_LEN);
    out[..n].copy_from_slice(&sd.avail()[4..4 + n]);
    sd.consume(4 + len);
    Ok(Some(n))
}

/// Seconds as f64 to ns, rounded to the nearest.
fn secs_f64_to_ns(t: f64) -> Option<i128> {
    if !t.is_finite() || t.abs() > 1e11 {
        return None;
    }
    let whole = t.floor();
    let frac_ns = ((t - whole) * 1e9).round();
    Some(whole as i128 * 1_000_000_000 + frac_ns as i128)
}

fn time_ns(tf: &TimeField, rec: &[u8]) -> Result<i128, LogErrorKind> {
    let bad = || {
        LogErrorKind::Malformed(
            "the time channel is outside the record or not a finite number".into(),
        )
    };
    match *tf {
        TimeField::F64(o) => {
            let b = rec.get(o..o + 8).ok_or_else(bad)?;
            secs_f64_to_ns(f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
                .ok_or_else(bad)
        }
        TimeField::F32(o) => {
            let b = rec.get(o..o + 4).ok_or_else(bad)?;
            secs_f64_to_ns(f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))).ok_or_else(bad)
        }
        TimeField::Int { f, conv } => {
            let raw = f.read(rec).ok_or_else(bad)?;
            let x = if f.signed { i128::from(raw as i64) } else { i128::from(raw) };
            match conv {
                Conv::Identity => x.checked_mul(1_000_000_000).ok_or_else(bad),
                Conv::Linear { a: 0.0, b } => match (0..=9).find(|&k| b == 10f64.powi(-k)) {
                    Some(k) => x.checked_mul(10i128.pow(9 - k as u32)).ok_or_else(bad),
                    None => secs_f64_to_ns(b * x as f64).ok_or_else(bad),
                },
                Conv::Linear { a, b } => secs_f64_to_ns(a + b * x as f64).ok_or_else(bad),
                Conv::Other(t) => {
                    Err(LogErrorKind::Unsupported(format!("time conversion of type {t}")))
                }
            }
        }
    }
}

fn decode(
    plan: &CanPlan,
    rec: &[u8],
    start_ns: i128,
    vlsd: Option<&[u8]>,
) -> Result<LogRecord, LogErrorKind> {
    let t = (start_ns + time_ns(&plan.time, rec)?).max(0) as u128;
    let timestamp = Timestamp::with_digits(
        u64::try_from(t / 1_000_000_000).unwrap_or(u64::MAX),
        (t % 1_000_000_000) as u32,
        9,
    );
    let get = |f: Option<Field>| f.and_then(|f| f.read(rec));
    let flag = |f: Option<Field>| get(f).is_some_and(|v| v != 0);
    let channel = u16::try_from(get(plan.bus).unwrap_or(0)).unwrap_or(u16::MAX);
    let raw = get(plan.id).unwrap_or(0) as u32;
    let extended = match plan.ide {
        Some(_) => flag(plan.ide),
        None => raw & 0x8000_0000 != 0,
    };
    let raw = raw & 0x1FFF_FFFF;
    let direction = plan.dir.map(|_| if flag(plan.dir) { Direction::Tx } else { Direction::Rx });
    let dlc = get(plan.dlc).map(|v| v.min(15) as u8);
    let edl = flag(plan.edl);
    let payload: &[u8] = match plan.payload {
        Payload::Fixed { off, len } => rec.get(off..off + len).unwrap_or(&[]),
        Payload::VlsdCg(_) | Payload::VlsdSd => vlsd.unwrap_or(&[]),
        Payload::None => &[],
    };
    let dlen = get(plan.dlen).map(|v| v as usize).unwrap_or_else(|| match (dlc, edl) {
        (Some(d), true) => dlc_to_len(d),
        (Some(d), false) => usize::from(d).min(MAX_CLASSIC_LEN),
        (None, _) => payload.len(),
    });
    let id = || -> Result<CanId, LogErrorKind> {
        Ok(if extended { CanId::extended(raw)? } else { CanId::standard(raw)? })
    };
    let data = |n: usize| -> Result<&[u8], LogErrorKind> {
        payload.get(..n).ok_or_else(|| {
            LogErrorKind::Malformed(format!(
                "data length {n} exceeds the {} data bytes stored",
                payload.len()
            ))
        })
    };
    let (frame, len8_dlc) = match plan.kind {
        Kind::Remote => (Frame::new_rtr(id()?, dlc.unwrap_or(0).min(8))?, None),
        Kind::Error => {
            let flags = FrameFlags { error: true, ..FrameFlags::default() };
            let n = dlen.min(MAX_CLASSIC_LEN).min(payload.len());
            (Frame::with_flags(CanId::extended(raw)?, &payload[..n], flags)?, None)
        }
        Kind::Data if edl => {
            if !is_valid_fd_len(dlen) {
                return Err(LogErrorKind::Malformed(format!(
                    "{dlen} bytes is not a CAN FD length"
                )));
            }
            (Frame::new_fd(id()?, data(dlen)?, flag(plan.brs), flag(plan.esi))?, None)
        }
        Kind::Data => {
            if dlen > MAX_CLASSIC_LEN {
                return Err(LogErrorKind::Malformed(format!(
                    "{dlen} data bytes in a classic frame"
                )));
            }
            (Frame::new(id()?, data(dlen)?)?, dlc.filter(|&d| d > 8))
        }
    };
    Ok(LogRecord { timestamp, channel, frame, direction, len8_dlc })
}

// ---------------------------------------------------------------------------------------------
// The reader

#[derive(Debug, PartialEq, Eq, Clone, Copy)]
enum Phase {
    Id,
    Meta,
    Data,
    Done,
}

/// Random-access MDF4 bus-logging reader: `next_step` until [`Step::End`], answering every
/// [`Step::Need`] with [`Mf4Reader::provide`].
#[derive(Debug)]
pub struct Mf4Reader {
    io: Io,
    phase: Phase,
    fetch: Fetch,
    tasks: Vec<Task>,
    visited: HashSet<u64>,
    dgs: Vec<DgMeta>,
    start_ns: i128,
    cursors: Vec<Cursor>,
    stats: ReadStats,
}

impl Default for Mf4Reader {
    fn default() -> Self {
        Self::new()
    }
}

impl Mf4Reader {
    /// A reader at the start of a file.
    pub fn new() -> Self {
        Self {
            io: Io::default(),
            phase: Phase::Id,
            fetch: Fetch::default(),
            tasks: Vec::new(),
            visited: HashSet::new(),
            dgs: Vec::new(),
            start_ns: 0,
            cursors: Vec::new(),
            stats: ReadStats::default(),
        }
    }

    /// The bytes asked for by the last [`Step::Need`] (fewer only at the end of the file).
    pub fn provide(&mut self, offset: u64, bytes: &[u8]) {
        if self.io.want.is_some_and(|(o, _)| o == offset) {
            self.io.got.clear();
            self.io.got.extend_from_slice(bytes);
            self.io.ready = true;
        }
    }

    /// Counts so far.
    pub fn stats(&self) -> ReadStats {
        self.stats
    }

    /// The measurement start from the HD block, ns since the epoch.
    pub fn start_nanos(&self) -> i128 {
        self.start_ns
    }

    /// The next step.
    pub fn next_step(&mut self) -> Step {
        let s = self.advance();
        match &s {
            Step::Record(_) => self.stats.records += 1,
            Step::Error(_) => self.stats.errors += 1,
            _ => {}
        }
        s
    }

    fn need(&self) -> Step {
        match self.io.want {
            Some((offset, len)) => Step::Need { offset, len },
            None => Step::End,
        }
    }

    fn fail(&mut self, e: LogError) -> Step {
        self.phase = Phase::Done;
        Step::Error(e)
    }

    fn advance(&mut self) -> Step {
        loop {
            match self.phase {
                Phase::Done => return Step::End,
                Phase::Id => {
                    let Some(b) = self.io.take(0, 64) else { return self.need() };
                    if b.len() < 64 {
                        return self
                            .fail(err(0, LogErrorKind::Truncated("the identification block")));
                    }
                    if &b[..8] != b"MDF     " && &b[..8] != b"UnFinMF " {
                        let found = String::from_utf8_lossy(&b[..8]).into_owned();
                        return self.fail(err(
                            0,
                            LogErrorKind::BadMagic { expected: "\"MDF     \"", found },
                        ));
                    }
                    let version = rd16(b, 28);
                    if !(400..500).contains(&version) {
                        return self.fail(err(
                            28,
                            LogErrorKind::Unsupported(format!("MDF version {version} (only 4.x)")),
                        ));
                    }
                    self.tasks.push(Task::Hd);
                    self.phase = Phase::Meta;
                }
                Phase::Meta => match self.meta_step() {
                    Ok(true) => {}
                    Ok(false) => return self.need(),
                    Err(e) => return self.fail(e),
                },
                Phase::Data => return self.data_step(),
            }
        }
    }

    /// One metadata task; Ok(false) while waiting for bytes.
    fn meta_step(&mut self) -> Result<bool, LogError> {
        let Some(&task) = self.tasks.last() else {
            self.resolve()?;
            self.phase = Phase::Data;
            return Ok(true);
        };
        let addr = match task {
            Task::Hd => 64,
            Task::Dg(a) => a,
            Task::Cg { addr, .. }
            | Task::Cn { addr, .. }
            | Task::Tx { addr, .. }
            | Task::Cc { addr, .. } => addr,
        };
        if addr == 0 {
            self.tasks.pop();
            return Ok(true);
        }
        let Some(b) = self.fetch.get(&mut self.io, addr, MAX_META_BLOCK)? else { return Ok(false) };
        self.tasks.pop();
        // Texts and conversions may be shared (asammdf shares them); blocks that link on may not.
        let chained = !matches!(task, Task::Tx { .. } | Task::Cc { .. });
        if chained && !self.visited.insert(addr) {
            return Err(malformed(addr, "a block is linked twice (a cycle in the block links)"));
        }
        if self.visited.len() > MAX_BLOCKS {
            return Err(err(
                addr,
                LogErrorKind::TooLarge {
                    what: "the metadata (blocks)",
                    size: self.visited.len() as u64,
                    max: MAX_BLOCKS as u64,
                },
            ));
        }
        let expect = |id: &[u8; 4]| -> Result<(), LogError> {
            if &b.id == id {
                Ok(())
            } else {
                Err(err(
                    addr,
                    LogErrorKind::BadMagic {
                        expected: "a block of the kind linked",
                        found: String::from_utf8_lossy(&b.id).into_owned(),
                    },
                ))
            }
        };
        match task {
            Task::Hd => {
                expect(b"##HD")?;
                self.start_ns = i128::from(rd64(&b.data, 0));
                self.tasks.push(Task::Dg(b.link(0)));
            }
            Task::Dg(_) => {
                expect(b"##DG")?;
                self.dgs.push(DgMeta {
                    addr,
                    data: b.link(2),
                    rec_id_size: b.data.first().copied().unwrap_or(0),
                    cgs: Vec::new(),
                });
                self.tasks.push(Task::Dg(b.link(0)));
                self.tasks.push(Task::Cg { addr: b.link(1), dg: self.dgs.len() - 1 });
            }
            Task::Cg { dg, .. } => {
                expect(b"##CG")?;
                let d = &b.data;
                let flags = rd16(d, 16);
                let size = if flags & 1 != 0 {
                    0
                } else {
                    u64::from(rd32(d, 24)) + u64::from(rd32(d, 28))
                };
                let cgs = &mut self.dgs[dg].cgs;
                cgs.push(CgMeta { addr, record_id: rd64(d, 0), flags, size, channels: Vec::new() });
                let cg = cgs.len() - 1;
                self.tasks.push(Task::Cg { addr: b.link(0), dg });
                self.tasks.push(Task::Cn {
                    addr: b.link(1),
                    dg,
                    cg,
                    parent: None,
                    depth: 0,
                    member: false,
                });
            }
            Task::Cn { dg, cg, parent, depth, member, .. } => {
                if &b.id != b"##CN" {
                    if member {
                        return Ok(true); // a composition that is an array (CA): not a structure
                    }
                    expect(b"##CN")?;
                }
                let d = &b.data;
                if d.len() < 16 {
                    return Err(malformed(addr, "channel block too short"));
                }
                let chs = &mut self.dgs[dg].cgs[cg].channels;
                if chs.len() >= MAX_CHANNELS {
                    return Err(err(
                        addr,
                        LogErrorKind::TooLarge {
                            what: "a channel group (channels)",
                            size: chs.len() as u64 + 1,
                            max: MAX_CHANNELS as u64,
                        },
                    ));
                }
                chs.push(ChMeta {
                    name: String::new(),
                    parent,
                    cn_type: d[0],
                    dtype: d[2],
                    bit_off: d[3],
                    byte_off: rd32(d, 4),
                    bits: rd32(d, 8),
                    data_link: b.link(5),
                    conv: Conv::Identity,
                    addr,
                });
                let ch = chs.len() - 1;
                self.tasks.push(Task::Cn { addr: b.link(0), dg, cg, parent, depth, member });
                if depth < 4 && b.link(1) != 0 {
                    self.tasks.push(Task::Cn {
                        addr: b.link(1),
                        dg,
                        cg,
                        parent: Some(ch),
                        depth: depth + 1,
                        member: true,
                    });
                }
                self.tasks.push(Task::Tx { addr: b.link(2), dg, cg, ch });
                if matches!(d[0], 2 | 3) {
                    self.tasks.push(Task::Cc { addr: b.link(4), dg, cg, ch });
                }
            }
            Task::Tx { dg, cg, ch, .. } => {
                let text = b.data.split(|&c| c == 0).next().unwrap_or(&[]);
                self.dgs[dg].cgs[cg].channels[ch].name =
                    String::from_utf8_lossy(&text[..text.len().min(256)]).into_owned();
            }
            Task::Cc { dg, cg, ch, .. } => {
                expect(b"##CC")?;
                let d = &b.data;
                let conv = match d.first().copied().unwrap_or(0) {
                    0 => Conv::Identity,
                    1 => Conv::Linear {
                        a: f64::from_bits(rd64(d, 24)),
                        b: f64::from_bits(rd64(d, 32)),
                    },
                    t => Conv::Other(t),
                };
                self.dgs[dg].cgs[cg].channels[ch].conv = conv;
            }
        }
        Ok(true)
    }

    /// Build the cursors from the metadata.
    fn resolve(&mut self) -> Result<(), LogError> {
        let dgs = std::mem::take(&mut self.dgs);
        for dg in dgs {
            let mut runs = Vec::new();
            let mut any_can = false;
            for cg in &dg.cgs {
                let can = plan_for(cg, &dg)?;
                any_can |= can.is_some();
                runs.push(CgRun {
                    addr: cg.addr,
                    record_id: cg.record_id,
                    size: cg.size as usize,
                    vlsd: cg.flags & 1 != 0,
                    can,
                    ring: VecDeque::new(),
                    vlsd_pos: 0,
                    index: 0,
                });
            }
            if !any_can {
                continue;
            }
            if dg.rec_id_size == 0 && runs.len() > 1 {
                return Err(malformed(
                    dg.addr,
                    "a sorted data group (record id size 0) with several channel groups",
                ));
            }
            if !matches!(dg.rec_id_size, 0 | 1 | 2 | 4 | 8) {
                return Err(malformed(dg.addr, format!("record id size {}", dg.rec_id_size)));
            }
            for r in &runs {
                if r.size > MAX_RECORD {
                    return Err(err(
                        r.addr,
                        LogErrorKind::TooLarge {
                            what: "a record",
                            size: r.size as u64,
                            max: MAX_RECORD as u64,
                        },
                    ));
                }
            }
            // VLSD channels that point at a CG of this data group.
            let addrs: Vec<u64> = dg.cgs.iter().map(|c| c.addr).collect();
            for (i, cg) in dg.cgs.iter().enumerate() {
                let Some(plan) = runs[i].can.as_mut() else { continue };
                if let Payload::VlsdSd = plan.payload {
                    let link = data_bytes_link(cg);
                    if let Some(j) = addrs.iter().position(|&a| a == link) {
                        plan.payload = Payload::VlsdCg(j);
                        if !runs[j].vlsd {
                            return Err(malformed(
                                cg.addr,
                                "a VLSD channel refers to a channel group that is not VLSD",
                            ));
                        }
                    } else {
                        plan.sd = Some(Stream::new(link));
                    }
                }
            }
            if self.cursors.len() == MAX_GROUPS {
                return Err(err(
                    dg.addr,
                    LogErrorKind::TooLarge {
                        what: "the data groups with CAN frames",
                        size: MAX_GROUPS as u64 + 1,
                        max: MAX_GROUPS as u64,
                    },
                ));
            }
            self.cursors.push(Cursor {
                stream: Stream::new(dg.data),
                rec_id_size: usize::from(dg.rec_id_size),
                cgs: runs,
                head: None,
                done: false,
                dg_addr: dg.addr,
            });
        }
        if self.cursors.is_empty() {
            return Err(err(64, LogErrorKind::Unsupported(
                "no CAN bus logging channel group (CAN_DataFrame, CAN_RemoteFrame, CAN_ErrorFrame) in the file".into(),
            )));
        }
        Ok(())
    }

    fn data_step(&mut self) -> Step {
        // Fill every cursor's head, then hand out the earliest.
        for i in 0..self.cursors.len() {
            loop {
                let c = &mut self.cursors[i];
                if c.head.is_some() || c.done {
                    break;
                }
                match c.advance(&mut self.io, self.start_ns, &mut self.visited) {
                    Ok(Adv::Record(r)) => c.head = Some(r),
                    Ok(Adv::Skipped) => {
                        self.stats.skipped += u64::from(c.cgs.iter().all(|g| !g.vlsd))
                    }
                    Ok(Adv::Pending) => return self.need(),
                    Ok(Adv::End) => c.done = true,
                    Err(e) => return Step::Error(e),
                }
            }
        }
        let best = self
            .cursors
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.head.map(|h| (h.timestamp.as_nanos(), i)))
            .min();
        match best {
            Some((_, i)) => Step::Record(self.cursors[i].head.take().expect("a head")),
            None => {
                self.phase = Phase::Done;
                Step::End
            }
        }
    }
}

fn data_bytes_link(cg: &CgMeta) -> u64 {
    cg.channels
        .iter()
        .find(|c| member_name(c, cg).is_some_and(|(_, m)| m == "DataBytes"))
        .map_or(0, |c| c.data_link)
}

/// (frame kind, member name) of a bus logging member channel.
fn member_name<'a>(c: &'a ChMeta, cg: &'a CgMeta) -> Option<(Kind, &'a str)> {
    let kind_of = |s: &str| match s {
        "CAN_DataFrame" => Some(Kind::Data),
        "CAN_RemoteFrame" => Some(Kind::Remote),
        "CAN_ErrorFrame" => Some(Kind::Error),
        _ => None,
    };
    if let Some(dot) = c.name.rfind('.') {
        let (prefix, member) = (&c.name[..dot], &c.name[dot + 1..]);
        let prefix = prefix.rsplit('.').next().unwrap_or(prefix);
        if let Some(k) = kind_of(prefix) {
            return Some((k, member));
        }
    }
    let parent = &cg.channels[c.parent?];
    kind_of(&parent.name).map(|k| (k, c.name.as_str()))
}

fn plan_for(cg: &CgMeta, dg: &DgMeta) -> Result<Option<CanPlan>, LogError> {
    if cg.flags & 1 != 0 {
        return Ok(None);
    }
    let mut kind = None;
    let mut time = None;
    let (mut bus, mut id, mut ide, mut dlc, mut dlen, mut dir, mut edl, mut brs, mut esi) =
        (None, None, None, None, None, None, None, None, None);
    let mut payload = Payload::None;
    let mut payload_off = None;
    let field = |c: &ChMeta| -> Result<Field, LogError> {
        if !matches!(c.dtype, 0 | 2) || c.bits == 0 || c.bits > 64 || c.bit_off > 7 {
            return Err(err(
                c.addr,
                LogErrorKind::Unsupported(format!(
                "bus logging member {:?}: data type {} with {} bits (only little-endian integers)",
                c.name, c.dtype, c.bits
            )),
            ));
        }
        Ok(Field {
            byte_off: c.byte_off as usize,
            bit_off: c.bit_off,
            bits: c.bits,
            signed: c.dtype == 2,
        })
    };
    for c in &cg.channels {
        if matches!(c.cn_type, 2 | 3) && time.is_none() {
            if c.cn_type == 3 {
                return Err(err(
                    c.addr,
                    LogErrorKind::Unsupported(
                        "a virtual master (time from the record index)".into(),
                    ),
                ));
            }
            time = Some(match (c.dtype, c.bits) {
                (4, 64) if c.bit_off == 0 => TimeField::F64(c.byte_off as usize),
                (4, 32) if c.bit_off == 0 => TimeField::F32(c.byte_off as usize),
                (0 | 2, _) => TimeField::Int { f: field(c)?, conv: c.conv },
                _ => {
                    return Err(err(
                        c.addr,
                        LogErrorKind::Unsupported(format!(
                            "time channel of data type {} with {} bits",
                            c.dtype, c.bits
                        )),
                    ))
                }
            });
            continue;
        }
        let Some((k, m)) = member_name(c, cg) else {
            if let Some(k) = match c.name.as_str() {
                "CAN_DataFrame" => Some(Kind::Data),
                "CAN_RemoteFrame" => Some(Kind::Remote),
                "CAN_ErrorFrame" => Some(Kind::Error),
                _ => None,
            } {
                kind = Some(k);
            }
            continue;
        };
        kind = Some(k);
        match m {
            "BusChannel" => bus = Some(field(c)?),
            "ID" => id = Some(field(c)?),
            "IDE" => ide = Some(field(c)?),
            "DLC" => dlc = Some(field(c)?),
            "DataLength" => dlen = Some(field(c)?),
            "Dir" => dir = Some(field(c)?),
            "EDL" => edl = Some(field(c)?),
            "BRS" => brs = Some(field(c)?),
            "ESI" => esi = Some(field(c)?),
            "DataBytes" => {
                if c.cn_type == 1 {
                    payload = Payload::VlsdSd;
                    payload_off = Some(Field {
                        byte_off: c.byte_off as usize,
                        bit_off: c.bit_off,
                        bits: c.bits.clamp(1, 64),
                        signed: false,
                    });
                } else {
                    if c.bit_off != 0 || c.bits % 8 != 0 {
                        return Err(err(
                            c.addr,
                            LogErrorKind::Unsupported("DataBytes not byte aligned".into()),
                        ));
                    }
                    let len = (c.bits / 8) as usize;
                    if (c.byte_off as usize).saturating_add(len) > cg.size as usize {
                        return Err(malformed(c.addr, "DataBytes beyond the record"));
                    }
                    payload =
                        Payload::Fixed { off: c.byte_off as usize, len: len.min(MAX_DATA_LEN) };
                }
            }
            _ => {}
        }
    }
    let Some(kind) = kind else { return Ok(None) };
    let Some(time) = time else {
        return Err(err(
            cg.addr,
            LogErrorKind::Malformed(format!(
                "a CAN channel group without a time channel (data group at {})",
                dg.addr
            )),
        ));
    };
    if id.is_none() && kind != Kind::Error {
        return Err(err(
            cg.addr,
            LogErrorKind::Malformed("a CAN channel group without an ID member".into()),
        ));
    }
    Ok(Some(CanPlan {
        kind,
        time,
        bus,
        id,
        ide,
        dlc,
        dlen,
        payload,
        payload_off,
        dir,
        edl,
        brs,
        esi,
        sd: None,
    }))
}

#[cfg(test)]
mod tests;
