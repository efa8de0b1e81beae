//! Roughness from the ESTIMATED profile: plant (1 kHz truth) → sensors (DBC resolutions, the
//! plant's default noise) → observer → segmenter, compared with the same segmenter fed the
//! plant's true ζ. Both segmenters get the same time stamps, measured speed and estimator
//! validity, so their segments cover the same road.
//!
//! Print the tables with `cargo test --release --test it roughness_estimated:: -- --nocapture`.

use roadmu::dynamics::observer::{CornerObserver, MeasurementMode, ObserverConfig};
use roadmu::dynamics::plant::road::IsoClass as RoadClass;
use roadmu::dynamics::plant::{Driver, PiGains, Profile, Sensors, Vehicle, VehicleConfig};
use roadmu::dynamics::roughness::iso8608::IsoClass;
use roadmu::dynamics::roughness::segment::{
    RoughnessReport, SegmentValidity, Segmenter, SegmenterConfig,
};
use roadmu::dynamics::sim_bus::{dbc_sensor_config, measurement};
use roadmu::shell::sim::scenario::Scenario;

/// Plant step (truth rate) and observer sample time, s.
const DT_S: f64 = 1e-3;

/// The reports of the truth and the estimate segmenters over one drive.
struct Drive {
    truth: Vec<RoughnessReport>,
    estimate: Vec<RoughnessReport>,
}

fn drive(
    vehicle: VehicleConfig,
    mut driver: Driver,
    seconds: f64,
    seed: u64,
    mode: MeasurementMode,
) -> Drive {
    let mut car = Vehicle::<1>::new(vehicle, seed).expect("plant config");
    let mut bus = Sensors::<1>::new(&dbc_sensor_config(DT_S), DT_S, seed);
    let config = ObserverConfig { mode, ..ObserverConfig::default() };
    let mut obs = CornerObserver::new(config).expect("observer config");
    let mut seg_true = Segmenter::new(SegmenterConfig::default()).expect("segmenter");
    let mut seg_est = Segmenter::new(SegmenterConfig::default()).expect("segmenter");
    let (mut truth, mut estimate) = (Vec::new(), Vec::new());
    for k in 0..=(seconds / DT_S).round() as usize {
        if k > 0 {
            let inputs = driver.command(car.time_s(), car.truth().v_m_s, DT_S);
            car.step(DT_S, &inputs);
        }
        let tr = car.truth();
        let zeta = tr.corners[0].zeta_m;
        let sample = *bus.sample(tr);
        let e = obs.step(sample.t_s, &measurement(&sample)).corners[0];
        let (t, v, ok) = (sample.t_s, sample.vehicle_speed_m_s, e.validity.road_valid());
        truth.extend(seg_true.push(t, zeta, v, ok));
        estimate.extend(seg_est.push(t, e.road_m, v, ok));
    }
    Drive { truth, estimate }
}

/// Pairs of (truth, estimate) reports of the segments valid in both.
fn valid_pairs(d: &Drive) -> Vec<(RoughnessReport, RoughnessReport)> {
    d.truth
        .iter()
        .zip(&d.estimate)
        .inspect(|(a, b)| assert_eq!(a.sequence, b.sequence, "segments stay aligned"))
        .filter(|(a, b)| {
            a.validity == SegmentValidity::Valid && b.validity == SegmentValidity::Valid
        })
        .map(|(a, b)| (*a, *b))
        .collect()
}

fn constant_speed(class: RoadClass, speed_m_s: f64) -> (VehicleConfig, Driver) {
    let mut vehicle = VehicleConfig::default();
    vehicle.road.class = class;
    vehicle.initial_speed_m_s = speed_m_s;
    let driver = Driver::speed_control(Profile::constant(speed_m_s), PiGains::default());
    (vehicle, driver)
}

#[test]
fn class_is_recovered_from_the_estimated_profile_for_classes_b_to_e() {
    println!("class  segments  from zeta  from zeta_hat  Gd(n0) zeta_hat/zeta median [min, max]  IRI zeta_hat/zeta [min, max]");
    // Class A is printed for information: the issue asks for B–E from the estimate.
    for (k, class) in RoadClass::ALL.iter().enumerate().take(5) {
        // 60 km/h for 40 s: six 100 m segments after the observer converges.
        let (vehicle, driver) = constant_speed(*class, 60.0 / 3.6);
        let d = drive(vehicle, driver, 40.0, 77 + k as u64, MeasurementMode::Velocities);
        let pairs = valid_pairs(&d);
        let want = Some(IsoClass::ALL[k]);
        let from_true = pairs.iter().filter(|(a, _)| a.class == want).count();
        let from_est = pairs.iter().filter(|(_, b)| b.class == want).count();
        let mut ratio: Vec<f64> =
            pairs.iter().map(|(a, b)| b.gd_n0_m3.unwrap() / a.gd_n0_m3.unwrap()).collect();
        ratio.sort_by(f64::total_cmp);
        let mut iri: Vec<f64> =
            pairs.iter().map(|(a, b)| b.iri_m_per_km.unwrap() / a.iri_m_per_km.unwrap()).collect();
        iri.sort_by(f64::total_cmp);
        println!(
            "{}      {:>2}        {:>2}         {:>2}             {:.3} [{:.3}, {:.3}]                {:.3}, {:.3}",
            class.letter(),
            pairs.len(),
            from_true,
            from_est,
            ratio[ratio.len() / 2],
            ratio[0],
            ratio[ratio.len() - 1],
            iri[0],
            iri[iri.len() - 1]
        );
        assert!(pairs.len() >= 5, "{class:?}: {} valid segments", pairs.len());
        assert_eq!(from_true, pairs.len(), "{class:?}: {pairs:?}");
        if *class != RoadClass::A {
            assert_eq!(from_est, pairs.len(), "{class:?}: {pairs:?}");
        }
    }
}

/// The paper's two scenarios (Section IV-C, IV-D) from config/scenarios/: (vehicle, driver,
/// duration, seed).
fn paper_scenario(n: u8) -> (VehicleConfig, Driver, f64, u64) {
    let file = match n {
        1 => "scenario1_throttle.toml",
        _ => "scenario2_speed_dry_to_snow.toml",
    };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios").join(file);
    let s = Scenario::load(&path).expect("scenario file");
    (s.vehicle, s.driver, s.duration_s, s.seed)
}

/// IRI of truth and estimate per valid segment of both paper scenarios in one mode, printed;
/// returns (scenario, segment, relative error) for each.
fn paper_iri_errors(mode: MeasurementMode) -> Vec<(u8, u64, f64)> {
    let label = if mode == MeasurementMode::Velocities { "vel" } else { "acc" };
    println!("scenario  mode  segment  end s   IRI(zeta) m/km  IRI(zeta_hat) m/km  error %  class zeta/zeta_hat");
    let mut out = Vec::new();
    for n in [1u8, 2] {
        let (vehicle, driver, seconds, seed) = paper_scenario(n);
        let d = drive(vehicle, driver, seconds, seed, mode);
        let pairs = valid_pairs(&d);
        // 20 s accelerating from 10 m/s and 30 s at 15–20 m/s: at least three 100 m segments.
        assert!(pairs.len() >= 3, "scenario {n}: {:?}", d.estimate);
        for (a, b) in &pairs {
            let (ti, ei) = (a.iri_m_per_km.unwrap(), b.iri_m_per_km.unwrap());
            let err = ei / ti - 1.0;
            println!(
                "{n}         {label}   {:>2}       {:>5.1}   {ti:>6.2}          {ei:>6.2}              {:>+5.1}    {}/{}",
                a.sequence,
                a.end_time_s,
                100.0 * err,
                a.class.map_or('-', IsoClass::letter),
                b.class.map_or('-', IsoClass::letter)
            );
            out.push((n, a.sequence, err));
        }
    }
    out
}

#[test]
fn iri_from_the_accelerometer_mode_estimate_is_within_ten_percent_on_the_paper_scenarios() {
    for (n, segment, err) in paper_iri_errors(MeasurementMode::Accelerometers) {
        // Issue 9's target.
        assert!(err.abs() <= 0.10, "scenario {n} segment {segment}: error {err}");
    }
}

#[test]
fn iri_from_the_velocity_mode_estimate_is_within_ten_percent_on_the_paper_scenarios() {
    for (n, segment, err) in paper_iri_errors(MeasurementMode::Velocities) {
        // Issue 9's target. Measured +3.1..+9.6 %: ζ̂ carries excess power in the wheel-hop
        // band (examples/zeta_hat_band_power.rs), so this is the tighter of the two modes.
        assert!(err.abs() <= 0.10, "scenario {n} segment {segment}: error {err}");
    }
}
