//! Road roughness from the estimated profile: IRI (ASTM E1926) and ISO 8608 class, per segment.
//!
//! The paper motivates profile estimation with road roughness; this module turns the
//! observer's ζ̂(t) under each wheel into what road-condition users consume: the International
//! Roughness Index in m/km and the ISO 8608 class of every road segment (default 100 m).
//!
//! # Notation
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | ζ̂(t), ζ(s) | estimated profile height in time; profile height over distance | m |
//! | s, dx | travelled distance; spacing of the distance grid | m |
//! | v | vehicle speed over ground | m/s |
//! | z = [zs, żs, zu, żu] | golden-car state (in E1926's slope form: distance derivatives) | 1, 1/s |
//! | k1, k2, c, μ | golden-car parameters 653 s⁻², 63.3 s⁻², 6.0 s⁻¹, 0.15 | |
//! | ST, PR | exact discrete golden-car transition and slope-input response | |
//! | IRI | 1000·mean\|z1 − z3\| = mean\|żs − żu\|/v | m/km |
//! | n, n0 | spatial frequency; reference n0 = 0.1 | cycles/m |
//! | Gd(n), Gd(n0) | one-sided displacement PSD; its level at n0 (waviness 2) | m³ |
//!
//! # Files (one concept each)
//! - [`iri`] — the golden car and the online IRI meter (250 mm envelope, 11 m lead-in).
//! - [`iso8608`] — the class table and the Welch-based Gd(n0) fit.
//! - [`resample`] — ζ̂(t) onto a uniform distance grid using v.
//! - [`segment`] — the per-corner online segmenter that emits [`segment::RoughnessReport`]s.
//! - [`reference`] — the reference roughness of a stretch of a known profile (scoring).
//!
//! # On the bus: `ROADMU_ROUGH_<FL|FR|RL|RR>` (dbc/roadmu.dbc)
//!
//! One message per corner, IDs 0x320 (FL), 0x321 (FR), 0x322 (RL), 0x323 (RR), DLC 8,
//! little-endian (Intel) signals, E2E profile P01 with data ID = message ID. The daemon
//! (`crate::gateway::roughness_monitor`) sends the last closed segment at the cycle time
//! (GenMsgCycleTime 1000 ms), so a new segment is on the bus within one cycle of closing and
//! late listeners see the current value; before the first segment closes it sends validity 3
//! (Incomplete) with length 0.
//!
//! | bits | signal | type | scale, unit | meaning |
//! |---|---|---|---|---|
//! | 0..7 | `ROADMU_ROUGH_<c>_CRC` | u8 | 1 | E2E P01 CRC-8 |
//! | 8..11 | `ROADMU_ROUGH_<c>_Counter` | u4 | 1 | E2E P01 alive counter |
//! | 12..13 | `RoughValidity_<c>` | u2 | VAL_: 0 Valid, 1 LowSpeed, 2 Interrupted, 3 Incomplete | [`segment::SegmentValidity`] |
//! | 16..31 | `IRI_<c>` | u16 | 0.01 m/km, 0–655.35 | [`segment::RoughnessReport::iri_m_per_km`] |
//! | 32..34 | `IsoClass_<c>` | u3 | VAL_: 0 A … 7 H | [`iso8608::IsoClass::index`] |
//! | 40..55 | `RoughSegLength_<c>` | u16 | 0.1 m, 0–6553.5 | [`segment::RoughnessReport::length_m`] |
//! | 56..63 | `RoughSegSeq_<c>` | u8 | 1, wraps | [`segment::RoughnessReport::sequence`] mod 256 |
//!
//! IRI and class are meaningful only when validity is 0; otherwise the sender writes 0 there.
//! Class H's geometric mean corresponds to IRI ≈ 278 m/km, inside the IRI range.
//!
//! Invariants: never does I/O or reads a clock (time is the caller's sample time), never
//! allocates per sample (every buffer is sized in [`segment::Segmenter::new`]), never panics
//! on input, never reports a value as valid from a segment driven below the minimum speed or
//! bridged over invalid estimates for more than the configured fraction of it.

pub mod iri;
pub mod iso8608;
pub mod reference;
pub mod resample;
pub mod segment;
#[cfg(test)]
mod synthetic;
