//! The ROADMU_ROUGH_<corner> output messages in dbc/roadmu.dbc match the layout documented in
//! `roadmu::dynamics::roughness` and the validity / class enums of the core.

use can_dbc::{Dbc, MessageId, ValueDescription};
use roadmu::dynamics::roughness::iso8608::IsoClass;
use roadmu::dynamics::roughness::segment::SegmentValidity;

fn dbc() -> Dbc {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/dbc/roadmu.dbc"))
        .expect("dbc/roadmu.dbc is readable");
    Dbc::try_from(text.as_str()).expect("dbc/roadmu.dbc parses")
}

fn values(dbc: &Dbc, id: u16, signal: &str) -> Vec<(i64, String)> {
    dbc.value_descriptions
        .iter()
        .find_map(|v| match v {
            ValueDescription::Signal {
                message_id: MessageId::Standard(m),
                name,
                value_descriptions,
            } if *m == id && name == signal => {
                Some(value_descriptions.iter().map(|d| (d.id, d.description.clone())).collect())
            }
            _ => None,
        })
        .unwrap_or_default()
}

#[test]
fn rough_messages_have_the_documented_layout() {
    let dbc = dbc();
    for (i, corner) in ["FL", "FR", "RL", "RR"].iter().enumerate() {
        let id = 0x320 + i as u16;
        let name = format!("ROADMU_ROUGH_{corner}");
        let m = dbc
            .messages
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!(m.id, MessageId::Standard(id), "{name}");
        assert_eq!(m.size, 8, "{name}");
        let layout: Vec<(String, u64, u64, f64)> =
            m.signals.iter().map(|s| (s.name.clone(), s.start_bit, s.size, s.factor)).collect();
        let expected = [
            (format!("{name}_CRC"), 0, 8, 1.0),
            (format!("{name}_Counter"), 8, 4, 1.0),
            (format!("RoughValidity_{corner}"), 12, 2, 1.0),
            (format!("IRI_{corner}"), 16, 16, 0.01),
            (format!("IsoClass_{corner}"), 32, 3, 1.0),
            (format!("RoughSegLength_{corner}"), 40, 16, 0.1),
            (format!("RoughSegSeq_{corner}"), 56, 8, 1.0),
        ];
        assert_eq!(layout, expected, "{name}");

        let mut classes = values(&dbc, id, &format!("IsoClass_{corner}"));
        classes.sort();
        let want: Vec<(i64, String)> =
            IsoClass::ALL.iter().map(|c| (i64::from(c.index()), c.letter().to_string())).collect();
        assert_eq!(classes, want, "{name} class table");

        let mut validity = values(&dbc, id, &format!("RoughValidity_{corner}"));
        validity.sort();
        let want: Vec<(i64, String)> = [
            SegmentValidity::Valid,
            SegmentValidity::LowSpeed,
            SegmentValidity::Interrupted,
            SegmentValidity::Incomplete,
        ]
        .iter()
        .map(|v| (*v as i64, format!("{v:?}")))
        .collect();
        assert_eq!(validity, want, "{name} validity table");
    }
}
