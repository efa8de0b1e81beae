//! The segmenter's online path never allocates: the test binary's counting global allocator
//! (`common/counting_alloc.rs`) watches `Segmenter::push` over many segments (valid, low-speed,
//! interrupted) after construction.

use roadmu::dynamics::roughness::segment::{SegmentValidity, Segmenter, SegmenterConfig};

use crate::common::counting_alloc::allocations;

#[test]
fn push_never_allocates() {
    let mut seg = Segmenter::new(SegmenterConfig::default()).expect("default config is valid");
    let mut kinds = [0usize; 4];
    let (h, mut s, mut t): (f64, f64, f64) = (0.001, 0.0, 0.0);
    let before = allocations();
    for i in 0..200_000u32 {
        // 80 km/h, a 15 km/h stretch, a NaN and a time gap: every kind of segment closes.
        let v = if (40_000..70_000).contains(&i) { 15.0 / 3.6 } else { 80.0 / 3.6 };
        t += if i == 150_000 { 0.5 } else { h };
        s += v * h;
        let z =
            if i == 120_000 { f64::NAN } else { 0.01 * (s / 3.0).sin() + 0.002 * (s * 1.7).cos() };
        if let Some(r) = seg.push(t, z, v, true) {
            kinds[r.validity as usize] += 1;
        }
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations during push");
    assert!(kinds[SegmentValidity::Valid as usize] >= 20, "{kinds:?}");
    assert!(kinds[SegmentValidity::LowSpeed as usize] >= 1, "{kinds:?}");
    assert_eq!(kinds[SegmentValidity::Interrupted as usize], 2, "{kinds:?}");
}

/// The daemon's four-corner monitor (what the engine calls every observer step) does not
/// allocate either, nor does reading its output values.
#[test]
fn monitor_step_never_allocates() {
    use roadmu::dynamics::observer::{Estimate, Validity as ObsValidity};
    use roadmu::gateway::output_map::RoughQuantity;
    use roadmu::gateway::reason::Reasons;
    use roadmu::gateway::roughness_monitor::RoughnessMonitor;
    use roadmu::gateway::signal_map::Corner;

    let cfg = roadmu::shell::config::builtin().expect("built-in config");
    let mut m = RoughnessMonitor::new(cfg.roughness.as_ref());
    let mut est = Estimate::<4>::default();
    let mut reasons = [Reasons { observer: ObsValidity::VALID, inputs: 0 }; 4];
    let (h, v) = (0.001, 80.0 / 3.6);
    let (mut closed, mut interrupted) = (0usize, 0usize);
    let mut sum = 0.0;
    let before = allocations();
    for i in 0..100_000u32 {
        let t = f64::from(i) * h;
        for (k, c) in est.corners.iter_mut().enumerate() {
            c.road_m = 0.01 * (v * t / (3.0 + k as f64)).sin();
        }
        // RL's inputs time out for 0.2 s (longer than a bridge): its segment is interrupted.
        let out = (30_000..30_200).contains(&i);
        reasons[2].inputs = if out { Reasons::INPUT_TIMEOUT } else { 0 };
        m.step(t, v, &est, &reasons, |r| {
            closed += 1;
            interrupted += usize::from(r.report.validity == SegmentValidity::Interrupted);
        });
        for c in Corner::ALL {
            sum += m.value(c, RoughQuantity::Iri) + m.value(c, RoughQuantity::Sequence);
        }
    }
    assert_eq!(allocations() - before, 0, "allocations during step");
    // 100 s at 80 km/h = 2222 m: 22 segments per corner; RL's are 6, the interrupted one at
    // 667 m and 15 after it.
    assert_eq!((closed, interrupted), (4 * 22, 1), "segments closed");
    assert!(sum > 0.0);
}
