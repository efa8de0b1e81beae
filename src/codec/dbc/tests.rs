//! Load-level tests: whole DBC snippets through `Database::from_text`, decode and encode.

use super::*;
use crate::codec::e2e::{E2eSpec, Profile};
use crate::codec::frame::CanId;

const HEADER: &str = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\n";

fn load(body: &str) -> (Database, Vec<Warning>) {
    Database::from_text(&format!("{HEADER}{body}"), "t.dbc").unwrap()
}

fn load_err(body: &str) -> DbcError {
    Database::from_text(&format!("{HEADER}{body}"), "t.dbc").unwrap_err()
}

fn std_id(id: u32) -> CanId {
    CanId::standard(id).unwrap()
}

#[test]
fn project_dbc_loads_with_e2e_and_cycle_times() {
    let text = include_str!("../../../dbc/roadmu.dbc");
    let (db, warnings) = Database::from_text(text, "roadmu.dbc").unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    // The 14 input messages live below 0x300; outputs (0x300-0x33F) grow with features, so
    // they are not counted here. Every message of the project DBC is E2E-protected.
    let inputs: Vec<u32> =
        db.messages().iter().map(|m| m.id().raw()).filter(|&id| id < 0x300).collect();
    assert_eq!(
        inputs,
        [
            0x110, 0x111, 0x112, 0x113, 0x120, 0x121, 0x122, 0x123, 0x130, 0x131, 0x140, 0x150,
            0x160, 0x161
        ]
    );
    assert!(db.messages().iter().all(|m| m.e2e().is_some()));
    let m = db.message_by_name("SUSP_FL").unwrap();
    assert_eq!(m.id(), std_id(0x110));
    assert_eq!(m.length(), 8);
    assert_eq!(m.cycle_time_ms(), Some(1));
    assert_eq!(m.e2e(), Some(E2eSpec { profile: Profile::P01, data_id: 272 }));
    assert_eq!(m.line(), Some(13));
    let s = m.signal("SprungDisp_FL").unwrap();
    assert_eq!((s.unit(), s.factor(), s.min(), s.max()), ("m", 2e-5, -0.65536, 0.65534));
    assert!(s.is_signed());
    assert_eq!(s.line(), Some(16));
    assert!(std::ptr::eq(db.message_by_id(std_id(0x110)).unwrap(), m));
    assert!(db.message_by_id(std_id(0x111)).is_some());
    assert!(db.message_by_id(CanId::extended(0x110).unwrap()).is_none());
}

#[test]
fn project_dbc_roundtrips_its_range_limits() {
    let text = include_str!("../../../dbc/roadmu.dbc");
    let (db, _) = Database::from_text(text, "roadmu.dbc").unwrap();
    for m in db.messages() {
        for pick in [0, 1] {
            let values: Vec<f64> =
                m.signals().iter().map(|s| if pick == 0 { s.min() } else { s.max() }).collect();
            let mut out = [0u8; 8];
            m.encode(&values, &mut out).unwrap_or_else(|e| panic!("{}: {e}", m.name()));
            let mut back = vec![0.0; m.signal_count()];
            m.decode(&out, &mut back).unwrap();
            for (s, (a, b)) in m.signals().iter().zip(values.iter().zip(&back)) {
                // Decoded limits equal the DBC's printed limits up to half a raw step.
                assert!((a - b).abs() <= s.factor() / 2.0, "{} {a} {b}", s.name());
            }
        }
    }
}

#[test]
fn simple_multiplexing_selects_by_raw_value() {
    let (db, w) = load(
        "BO_ 100 MUX: 8 ECU\n SG_ Sel M : 0|8@1+ (1,0) [0|0] \"\" ECU\n \
         SG_ A m1 : 8|16@1+ (1,0) [0|0] \"\" ECU\n SG_ B m2 : 8|16@1- (1,0) [0|0] \"\" ECU\n \
         SG_ C : 24|8@1+ (1,0) [0|0] \"\" ECU\n",
    );
    assert!(w.is_empty(), "{w:?}");
    let m = db.message_by_name("MUX").unwrap();
    assert!(m.is_multiplexed());
    let mut v = vec![0.0; 4];
    let p = m.decode(&[2, 0xFE, 0xFF, 7, 0, 0, 0, 0], &mut v).unwrap();
    assert_eq!(p.iter().collect::<Vec<_>>(), vec![0, 2, 3]);
    assert_eq!(v[2], -2.0);
    assert!(v[1].is_nan());
    let p = m.decode(&[3, 0, 0, 0, 0, 0, 0, 0], &mut v).unwrap();
    assert_eq!(p.iter().collect::<Vec<_>>(), vec![0, 3], "unknown selector value: no branch");
    // Encode writes the selected branch only.
    let mut out = [0u8; 8];
    m.encode(&[1.0, 0x1234 as f64, -1.0, 9.0], &mut out).unwrap();
    assert_eq!(out, [1, 0x34, 0x12, 9, 0, 0, 0, 0]);
    m.encode(&[2.0, 0x1234 as f64, -1.0, 9.0], &mut out).unwrap();
    assert_eq!(out, [2, 0xFF, 0xFF, 9, 0, 0, 0, 0]);
    assert_eq!(m.active_signals(&[2.0, 0.0, 0.0, 0.0]).iter().collect::<Vec<_>>(), vec![0, 2, 3]);
}

#[test]
fn extended_multiplexing_with_nested_selectors_and_ranges() {
    let (db, w) = load(
        "BO_ 2147483748 EXT: 8 ECU\n SG_ S0 M : 0|4@1+ (1,0) [0|0] \"\" ECU\n \
         SG_ S1 m1M : 4|4@1+ (1,0) [0|0] \"\" ECU\n SG_ X m0 : 8|8@1+ (1,0) [0|0] \"\" ECU\n \
         SG_ Y m5 : 16|8@1+ (1,0) [0|0] \"\" ECU\n\n\
         SG_MUL_VAL_ 2147483748 S1 S0 1-1;\nSG_MUL_VAL_ 2147483748 X S1 2-3, 7-7;\n\
         SG_MUL_VAL_ 2147483748 Y S0 4-6;\n",
    );
    assert!(w.is_empty(), "{w:?}");
    let m = db.message_by_id(CanId::extended(100).unwrap()).unwrap();
    let mut v = vec![0.0; 4];
    let present = |d: &[u8], v: &mut Vec<f64>| m.decode(d, v).unwrap().iter().collect::<Vec<_>>();
    assert_eq!(present(&[0x31, 9, 8, 0, 0, 0, 0, 0], &mut v), vec![0, 1, 2], "S0=1, S1=3");
    assert_eq!(v[2], 9.0);
    assert_eq!(present(&[0x71, 9, 8, 0, 0, 0, 0, 0], &mut v), vec![0, 1, 2], "S1=7");
    assert_eq!(present(&[0x41, 9, 8, 0, 0, 0, 0, 0], &mut v), vec![0, 1], "S1=4 selects nothing");
    assert_eq!(present(&[0x35, 9, 8, 0, 0, 0, 0, 0], &mut v), vec![0, 3], "S0=5: S1 absent");
    assert_eq!(v[3], 8.0);
    // raw_values yields exactly the present signals with decode_raw's bits, in order.
    let mut raws = [0u64; 4];
    for d in
        [[0x31u8, 9, 8, 0, 0, 0, 0, 0], [0x41, 9, 8, 0, 0, 0, 0, 0], [0x35, 9, 8, 0, 0, 0, 0, 0]]
    {
        let set = m.decode_raw(&d, &mut raws).unwrap();
        let want: Vec<_> = set.iter().map(|i| (i, raws[i])).collect();
        let got: Vec<_> = m.raw_values(&d).map(|(i, s, r)| (i, r, s.name().to_string())).collect();
        assert_eq!(got.iter().map(|g| (g.0, g.1)).collect::<Vec<_>>(), want, "{d:?}");
        assert!(got.iter().all(|g| g.2 == m.signals()[g.0].name()));
    }
    // Encode: S1 is written only when S0 selects it, X only when S1 does.
    let mut out = [0u8; 8];
    m.encode(&[1.0, 2.0, 0xAB as f64, 0xCD as f64], &mut out).unwrap();
    assert_eq!(out[..3], [0x21, 0xAB, 0x00]);
    m.encode(&[6.0, 2.0, 0xAB as f64, 0xCD as f64], &mut out).unwrap();
    assert_eq!(out[..3], [0x06, 0x00, 0xCD]);
}

#[test]
fn multiplexed_signal_without_sg_mul_val_in_multi_mux_message_warns() {
    let (db, w) = load(
        "BO_ 1 M2: 8 ECU\n SG_ A M : 0|4@1+ (1,0) [0|0] \"\" ECU\n \
         SG_ B M : 4|4@1+ (1,0) [0|0] \"\" ECU\n SG_ C m1 : 8|8@1+ (1,0) [0|0] \"\" ECU\n",
    );
    assert_eq!(w.len(), 1);
    assert!(w[0].message.contains("always present"), "{}", w[0]);
    assert_eq!(w[0].line, Some(12));
    let m = db.message_by_name("M2").unwrap();
    let mut v = vec![0.0; 3];
    assert_eq!(m.decode(&[0; 8], &mut v).unwrap().len(), 3);
}

#[test]
fn ids_above_11_bits_without_flag_warn_and_become_extended() {
    let (db, w) = load(
        "BO_ 103596083 BSM_LEFT: 8 ECU\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" ECU\n\
         BO_ 1075054137 BAD: 8 ECU\n SG_ B : 0|8@1+ (1,0) [0|0] \"\" ECU\n\
         BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n\
         BO_ 2047 LAST: 1 ECU\n SG_ C : 0|8@1+ (1,0) [0|0] \"\" ECU\n",
    );
    assert_eq!(w.len(), 3, "{w:?}");
    assert_eq!(w[0].line, Some(9));
    assert!(w[0].message.contains("taken as the extended id 0x62CC033"), "{}", w[0]);
    assert_eq!(w[1].line, Some(11));
    assert!(w[1].message.contains("skipped"));
    assert_eq!(w[2].line, Some(13));
    let m = db.message_by_id(CanId::extended(0x62C_C033).unwrap()).unwrap();
    assert_eq!(m.name(), "BSM_LEFT");
    assert!(db.message_by_name("BAD").is_none());
    assert!(db.message_by_id(std_id(0x7FF)).is_some());
    // can-dbc would have truncated 0x62CC033 to 0xC033; nothing may answer to that.
    assert!(db.message_by_id(CanId::extended(0xC033).unwrap()).is_none());
}

#[test]
fn fd_64_byte_message_and_floats() {
    let (db, w) = load(
        "BO_ 200 FD: 64 ECU\n SG_ F32 : 0|32@1- (1,0) [0|0] \"\" ECU\n \
         SG_ F64 : 455|64@0- (2,1) [0|0] \"\" ECU\n SG_ Last : 504|8@1+ (1,0) [0|0] \"\" ECU\n\n\
         SIG_VALTYPE_ 200 F32 : 1;\nSIG_VALTYPE_ 200 F64 : 2;\n",
    );
    assert!(w.is_empty(), "{w:?}");
    let m = db.message_by_name("FD").unwrap();
    assert_eq!(m.signals()[0].value_type(), ValueType::Float32);
    assert_eq!(m.signals()[1].value_type(), ValueType::Float64);
    let mut d = [0u8; 64];
    d[..4].copy_from_slice(&(-0.75f32).to_le_bytes());
    d[56..64].copy_from_slice(&3.5f64.to_be_bytes());
    d[63] = 0x42; // overlaps F64's last byte on purpose: Intel byte 63
    let mut v = vec![0.0; 3];
    m.decode(&d, &mut v).unwrap();
    assert_eq!(v[0], -0.75);
    assert_eq!(v[2], 66.0);
    let f64_bits = u64::from_be_bytes(d[56..64].try_into().unwrap());
    assert_eq!(v[1], f64::from_bits(f64_bits) * 2.0 + 1.0);
    let mut out = [0u8; 64];
    m.encode_with(&v, &mut out, RangeCheck::BitsOnly).unwrap();
    assert_eq!(out, d);
}

#[test]
fn short_payload_marks_far_signals_absent() {
    let (db, _) = load(
        "BO_ 5 S: 8 ECU\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" ECU\n SG_ B : 56|8@1+ (1,0) [0|0] \"\" ECU\n",
    );
    let m = db.message_by_name("S").unwrap();
    let mut v = vec![0.0; 2];
    let p = m.decode(&[1, 2, 3], &mut v).unwrap();
    assert_eq!(p.iter().collect::<Vec<_>>(), vec![0]);
    assert!(v[1].is_nan());
    assert_eq!(m.raw_values(&[1, 2, 3]).map(|(i, _, r)| (i, r)).collect::<Vec<_>>(), [(0, 1)]);
    let all = [1, 2, 3, 4, 5, 6, 7, 8];
    assert_eq!(m.raw_values(&all).map(|(i, _, r)| (i, r)).collect::<Vec<_>>(), [(0, 1), (1, 8)]);
    assert!(matches!(m.decode(&[0; 8], &mut [0.0; 1]), Err(DecodeError::OutputTooShort { .. })));
}

#[test]
fn value_tables_and_comments() {
    let (db, w) = load(
        "BO_ 7 G: 1 ECU\n SG_ Gear : 0|4@1- (1,0) [-1|6] \"\" ECU\n\n\
         CM_ BO_ 7 \"gear box\";\nCM_ SG_ 7 Gear \"selected gear\";\n\
         VAL_ 7 Gear -1 \"R\" 0 \"N\" 1 \"D1\" ;\nVAL_ 7 Nope 1 \"x\" ;\n",
    );
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].line, Some(15));
    let m = db.message_by_name("G").unwrap();
    assert_eq!(m.comment(), Some("gear box"));
    let s = &m.signals()[0];
    assert_eq!(s.comment(), Some("selected gear"));
    assert_eq!(s.choice(-1), Some("R"));
    assert_eq!(s.choice(s.raw_as_i64(0xF)), Some("R"));
    assert_eq!(s.choice_raw("D1"), Some(1));
    assert_eq!(s.choice(5), None);
}

#[test]
fn invalid_definitions_are_errors_naming_the_line() {
    let e = load_err(
        "BO_ 1 A: 8 ECU\n SG_ F : 0|16@1- (1,0) [0|0] \"\" ECU\n\nSIG_VALTYPE_ 1 F : 1;\n",
    );
    assert!(matches!(e, DbcError::Invalid { line: Some(12), .. }), "{e}");
    assert!(e.to_string().starts_with("t.dbc:12: "), "{e}");
    let e = load_err("BO_ 1 A: 65 ECU\n SG_ F : 0|8@1+ (1,0) [0|0] \"\" ECU\n");
    assert!(matches!(e, DbcError::Invalid { line: Some(9), .. }), "{e}");
    let e = load_err("BO_ 1 A: 8 ECU\n SG_ F : 0|8@1+ (1,0) [0|0] \"\" ECU\nBO_ 1x B: 8 ECU\n");
    assert!(matches!(e, DbcError::Syntax { line: 11, .. }), "{e}");
    let e = load_err(
        "BO_ 1 A: 8 ECU\n SG_ F : 0|8@1+ (1,0) [0|0] \"\" ECU\n\n\
         BA_DEF_ BO_ \"E2EProfile\" ENUM \"None\",\"P01\",\"P02\",\"P05\",\"P11\";\n\
         BA_DEF_ BO_ \"E2EDataID\" INT 0 65535;\nBA_ \"E2EProfile\" BO_ 1 2;\nBA_ \"E2EDataID\" BO_ 1 300;\n",
    );
    assert!(matches!(e, DbcError::Invalid { line: Some(15), .. }), "P02 id > 255: {e}");
}

#[test]
fn duplicate_ids_and_oversized_signals_warn() {
    let (db, w) = load(
        "BO_ 9 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" ECU\n SG_ Far : 504|16@1+ (1,0) [0|0] \"\" ECU\n \
         SG_ Beyond : 60|8@1+ (1,0) [0|0] \"\" ECU\nBO_ 9 B: 8 ECU\n SG_ Y : 0|8@1+ (1,0) [0|0] \"\" ECU\n",
    );
    assert_eq!(w.len(), 3, "{w:?}");
    assert_eq!(w[0].line, Some(11));
    assert_eq!(w[1].line, Some(12));
    assert_eq!(w[2].line, Some(13));
    let m = db.message_by_name("A").unwrap();
    assert_eq!(m.signal_count(), 2);
    assert!(db.message_by_name("B").is_none());
    let mut v = [0.0; 2];
    assert_eq!(m.decode(&[0; 8], &mut v).unwrap().len(), 1, "Beyond needs 8+ bytes of 9");
}

#[test]
fn encode_errors_name_the_signal_and_write_nothing() {
    let (db, _) = load("BO_ 3 E: 2 ECU\n SG_ T : 0|8@1+ (0.5,0) [0|100] \"C\" ECU\n");
    let m = db.message_by_name("E").unwrap();
    let mut out = [0xEEu8; 2];
    let e = m.encode(&[101.0], &mut out).unwrap_err();
    assert_eq!(e.to_string(), "signal T: 101 is outside its range [0, 100]");
    assert_eq!(out, [0xEE, 0xEE]);
    let e = m.encode_with(&[128.0], &mut out, RangeCheck::BitsOnly).unwrap_err();
    assert!(e.to_string().contains("does not fit 8 unsigned bits"), "{e}");
    assert_eq!(m.encode_with(&[127.5], &mut out, RangeCheck::BitsOnly), Ok(2));
    assert_eq!(out, [255, 0]);
    assert!(matches!(m.encode(&[], &mut out), Err(EncodeError::ValuesTooShort { .. })));
    assert!(matches!(m.encode(&[1.0], &mut [0u8; 1]), Err(EncodeError::OutputTooShort { .. })));
}

#[test]
fn encode_frame_applies_e2e_and_makes_fd_frames() {
    let text = include_str!("../../../dbc/roadmu.dbc");
    let (db, _) = Database::from_text(text, "roadmu.dbc").unwrap();
    let plan = db.message_by_name("VEHICLE_SPEED").unwrap();
    let values = [0.0, 0.0, 12.5];
    let f = plan.encode_frame(&values, RangeCheck::MinMax, Some(7)).unwrap();
    assert_eq!(f.id(), plan.id());
    assert_eq!(f.data()[1] & 0x0F, 7);
    let mut rx = crate::codec::e2e::E2eChecker::new(plan.e2e().unwrap(), 1);
    assert_eq!(rx.check(f.data()), crate::codec::e2e::E2eStatus::Initial);
    let plain = plan.encode_frame(&values, RangeCheck::MinMax, None).unwrap();
    assert_eq!(plain.data()[..2], [0, 0], "no counter: signals as given");
    let (fd, _) = load("BO_ 9 F: 10 ECU\n SG_ A : 72|8@1+ (1,0) [0|0] \"\" ECU\n");
    let f =
        fd.message_by_name("F").unwrap().encode_frame(&[5.0], RangeCheck::MinMax, None).unwrap();
    assert!(f.flags.fd);
    assert_eq!(f.len(), 12, "10 bytes padded to the FD length 12");
    assert_eq!(f.data()[9], 5);
}

#[test]
fn raw_decode_and_encode_are_exact_for_64_bit_integers() {
    let (db, _) = load("BO_ 4 R: 8 ECU\n SG_ Big : 0|64@1+ (1,0) [0|0] \"\" ECU\n");
    let m = db.message_by_name("R").unwrap();
    let d = [0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFE];
    let mut raw = [0u64; 1];
    m.decode_raw(&d, &mut raw).unwrap();
    assert_eq!(raw[0], 0xFEFF_FFFF_FFFF_FFFF);
    let mut out = [0u8; 8];
    m.encode_raw(&raw, &mut out).unwrap();
    assert_eq!(out, d);
}

/// Names as Vector CANdb++ writes them: `BO_`/`SG_`/`BU_` names cut to 32 characters, the
/// full names in the `System…LongSymbol` attributes (which cantools reads the same way).
#[test]
fn long_names_come_from_the_long_symbol_attributes() {
    let text = r#"VERSION ""
BS_:
BU_: ECU_WithAVeryLongNodeNameBeyond Other
BO_ 256 VeryLongMessageNameThatExceedsTh: 8 ECU_WithAVeryLongNodeNameBeyond
 SG_ ASignalNameLongerThanThirtyTwo_C : 0|16@1+ (0.1,0) [0|6553.5] "km/h" Other
 SG_ Short : 16|8@1+ (1,0) [0|255] "" Other
BO_ 257 Plain: 1 Other
 SG_ P : 0|8@1+ (1,0) [0|255] "" Other
BA_DEF_ BO_ "SystemMessageLongSymbol" STRING ;
BA_DEF_ SG_ "SystemSignalLongSymbol" STRING ;
BA_DEF_ BU_ "SystemNodeLongSymbol" STRING ;
BA_DEF_DEF_ "SystemMessageLongSymbol" "";
BA_DEF_DEF_ "SystemSignalLongSymbol" "";
BA_DEF_DEF_ "SystemNodeLongSymbol" "";
BA_ "SystemNodeLongSymbol" BU_ ECU_WithAVeryLongNodeNameBeyond "ECU_WithAVeryLongNodeNameBeyondThirtyTwoCharacters";
BA_ "SystemMessageLongSymbol" BO_ 256 "VeryLongMessageNameThatExceedsThirtyTwoCharacters";
BA_ "SystemSignalLongSymbol" SG_ 256 ASignalNameLongerThanThirtyTwo_C "ASignalNameLongerThanThirtyTwo_Characters_Really";
"#;
    let (db, warnings) = Database::from_text(text, "long.dbc").unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let m = db.message_by_id(std_id(256)).unwrap();
    assert_eq!(m.name(), "VeryLongMessageNameThatExceedsTh");
    assert_eq!(m.long_name(), "VeryLongMessageNameThatExceedsThirtyTwoCharacters");
    assert_eq!(m.signals()[0].long_name(), "ASignalNameLongerThanThirtyTwo_Characters_Really");
    assert_eq!(m.signals()[1].long_name(), "Short", "no attribute: the short name");
    assert_eq!(db.message_by_id(std_id(257)).unwrap().long_name(), "Plain");
    assert_eq!(
        db.node_long_name("ECU_WithAVeryLongNodeNameBeyond"),
        "ECU_WithAVeryLongNodeNameBeyondThirtyTwoCharacters"
    );
    assert_eq!(db.node_long_name("Other"), "Other");
}
