//! ISO 8608 class and IRI recovered from the TRUE profile of the plant's road generator
//! (`dynamics::plant::road`), driven through the online segmenter in the time domain.

use roadmu::dynamics::plant::road::{IsoClass as RoadClass, RoadConfig, Track};
use roadmu::dynamics::roughness::iso8608::IsoClass;
use roadmu::dynamics::roughness::segment::{SegmentValidity, Segmenter, SegmenterConfig};

/// Drive `length_m` of a class-`class` road at constant `speed_m_s`, sampling ζ at `rate_hz`
/// as the tire sees it (the plant's contact-patch envelope): the reports of every segment.
fn drive_true_profile(
    class: RoadClass,
    seed: u64,
    speed_m_s: f64,
    rate_hz: f64,
    length_m: f64,
) -> Vec<roadmu::dynamics::roughness::segment::RoughnessReport> {
    let config = RoadConfig { class, ..RoadConfig::default() };
    let mut track = Track::new(&config, seed, 0, 0.0, 20.0);
    let mut seg = Segmenter::new(SegmenterConfig::default()).expect("default config");
    let h = 1.0 / rate_hz;
    let mut out = Vec::new();
    let steps = (length_m / speed_m_s * rate_hz) as usize;
    for i in 0..=steps {
        let t = i as f64 * h;
        let s = speed_m_s * t;
        track.extend_to(s);
        out.extend(seg.push(t, track.at(s).height_m, speed_m_s, true));
    }
    out
}

/// The roughness class with the same letter as a road generator class.
fn same(class: RoadClass) -> IsoClass {
    IsoClass::ALL[class as usize]
}

#[test]
fn class_is_recovered_from_the_true_profile_for_classes_a_to_e() {
    eprintln!("class  segments  recovered  Gd(n0)/class median  [min, max]  IRI median m/km");
    for (k, class) in RoadClass::ALL.iter().take(5).enumerate() {
        // 2 km at 60 km/h, 1 kHz: twenty 100 m segments per class.
        let reports = drive_true_profile(*class, 900 + k as u64, 60.0 / 3.6, 1000.0, 2000.0);
        let valid: Vec<_> =
            reports.iter().filter(|r| r.validity == SegmentValidity::Valid).collect();
        assert_eq!(valid.len(), 20, "{class:?}: {reports:?}");
        let hits = valid.iter().filter(|r| r.class == Some(same(*class))).count();
        let mut ratios: Vec<f64> =
            valid.iter().map(|r| r.gd_n0_m3.unwrap() / class.geometric_mean_m3()).collect();
        ratios.sort_by(f64::total_cmp);
        let mut iri: Vec<f64> = valid.iter().map(|r| r.iri_m_per_km.unwrap()).collect();
        iri.sort_by(f64::total_cmp);
        eprintln!(
            "{}      {:>2}        {:>2}         {:.3}               [{:.3}, {:.3}]  {:.2}",
            class.letter(),
            valid.len(),
            hits,
            ratios[10],
            ratios[0],
            ratios[19],
            iri[10]
        );
        // Every 100 m segment: the class is the road's.
        assert_eq!(hits, valid.len(), "{class:?}: ratios {ratios:?}");
        // The road's PSD at n0 is 0.988·Gd(n0) (first-order cut-off n00): the median segment
        // lands within 20 % of it (per-segment scatter of a random road is ~15–25 %).
        assert!((ratios[10] / 0.988 - 1.0).abs() < 0.2, "{class:?}: {ratios:?}");
        // The ISO-class ↔ IRI rule 0.543·√(Gd/1e-6) (issue 9), checked on the median: the
        // generator's cut-off at n00 removes a little long-wave roughness, per-segment IRI
        // scatters by ~15 %, so 20 %.
        let rule = 0.543 * (class.geometric_mean_m3() / 1e-6).sqrt();
        assert!((iri[10] / rule - 1.0).abs() < 0.2, "{class:?}: IRI {iri:?} vs {rule}");
    }
}
