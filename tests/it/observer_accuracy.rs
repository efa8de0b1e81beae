//! Accuracy of the observer against the plant simulator (issue 4's targets), on fixed seeds.
//!
//! Chain: plant (`dynamics::plant::Vehicle<1>`, 1 kHz truth) → sensors (cycle time, DBC
//! resolution, the plant's default noise) → observer → `dynamics::score::score_corner`. No
//! codec: the sensor sample is mapped to the observer's `Measurement` directly.
//!
//! The paper's two scenarios (Section IV-C, IV-D) come from the plant's scenario files (one
//! definition, shared with `roadmu simulate`):
//! 1. `config/scenarios/scenario1_throttle.toml`: open-loop throttle acceleration from 10 m/s
//!    on a class-D road, dry asphalt, 20 s;
//! 2. `config/scenarios/scenario2_speed_dry_to_snow.toml`: PI speed control on a low-slip speed
//!    profile, class D, dry asphalt then snow, 30 s.
//!
//! The tests run them with seed 2015 and sensor noise on (as `roadmu simulate --seed 2015
//! --noise` would). Print the full table with
//! `cargo test --release --test it observer_accuracy:: -- --nocapture`.

use roadmu::dynamics::observer::super_twisting::{Discretization, StaGains};
use roadmu::dynamics::observer::{
    ChannelGains, CornerEstimate, MeasurementMode, Observer, ObserverConfig, Validity,
};
use roadmu::dynamics::plant::{DriverInputs, Sensors, Vehicle};
use roadmu::dynamics::score::{score_corner, CornerScore, Quantity, TruthSeries};
use roadmu::dynamics::sim_bus::{dbc_sensor_config, measurement};
use roadmu::shell::sim::scenario::Scenario;
use std::path::Path;

/// Plant step (truth rate), s.
const PLANT_DT_S: f64 = 1e-3;

/// The paper's two scenarios, defined once in `config/scenarios/` (the plant's scenario files,
/// parsed by `shell::sim::scenario`, the same definitions `roadmu simulate` runs).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Paper {
    /// Paper IV-C: `scenario1_throttle.toml`.
    OpenLoopAcceleration,
    /// Paper IV-D: `scenario2_speed_dry_to_snow.toml`.
    SpeedControlDryToSnow,
}

impl Paper {
    fn load(self) -> Scenario {
        let file = match self {
            Paper::OpenLoopAcceleration => "scenario1_throttle.toml",
            Paper::SpeedControlDryToSnow => "scenario2_speed_dry_to_snow.toml",
        };
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios").join(file);
        Scenario::load(&path).unwrap_or_else(|e| panic!("{e:#}"))
    }

    fn duration_s(self) -> f64 {
        self.load().duration_s
    }
}

/// One run: its score, whether every estimate stayed finite, and corner 0's samples.
struct Run {
    score: CornerScore,
    finite: bool,
    samples: Vec<RoadSample>,
}

/// Corner 0 at one estimate: the ζ̂ error, the lift-off flag and the true load.
#[derive(Debug, Clone, Copy)]
struct RoadSample {
    /// ζ̂ − ζ, m.
    road_error_m: f64,
    /// The estimate carries `Validity::LIFT_OFF`.
    lift_off_flag: bool,
    /// True Fn, N (0: the tire is off the road).
    true_load_n: f64,
    /// Time since switch-on, s.
    since_switch_on_s: f64,
    /// The estimate carries `Validity::NOT_CONVERGED` (the residual test failed).
    not_converged: bool,
    /// True vehicle speed, m/s.
    speed_m_s: f64,
}

/// Switch-on time of the observer, s: the plant is already driving on the rough road, so the
/// observer starts from a non-equilibrium state (the convergence time is measured from here).
const SWITCH_ON_S: f64 = 1.0;

fn run(scenario: Paper, observer: ObserverConfig, sample_s: f64, seed: u64, seconds: f64) -> Run {
    let (mut scores, finite, samples) =
        run_corners::<1>(scenario, observer, sample_s, seed, seconds);
    Run { score: scores.remove(0), finite, samples }
}

/// Plant of N corners → sensors → `Observer<N>`; the score of every corner and corner 0's
/// samples.
fn run_corners<const N: usize>(
    scenario: Paper,
    observer: ObserverConfig,
    sample_s: f64,
    seed: u64,
    seconds: f64,
) -> (Vec<CornerScore>, bool, Vec<RoadSample>) {
    let sc = scenario.load();
    assert_eq!(sc.step_s, PLANT_DT_S, "the tests sample truth at the plant step");
    let mut car = Vehicle::<N>::new(sc.vehicle.clone(), seed).expect("plant config");
    let mut sensors = Sensors::<N>::new(&dbc_sensor_config(sample_s), PLANT_DT_S, seed);
    let mut driver = sc.driver;
    let mut obs = Observer::<N>::new(observer).expect("observer config");
    let every = (sample_s / PLANT_DT_S).round() as usize;
    let steps = (seconds / PLANT_DT_S).round() as usize;
    let mut truth: Vec<TruthSeries> = vec![TruthSeries::default(); N];
    let mut t_est = Vec::new();
    let mut est: Vec<Vec<CornerEstimate>> = vec![Vec::new(); N];
    let mut finite = true;
    let mut samples = Vec::new();
    for k in 0..=steps {
        if k > 0 {
            let inputs: DriverInputs = driver.command(car.time_s(), car.truth().v_m_s, PLANT_DT_S);
            car.step(PLANT_DT_S, &inputs);
        }
        let tr = car.truth();
        for (i, c) in tr.corners.iter().enumerate() {
            let t = &mut truth[i];
            t.t_s.push(tr.t_s);
            t.road_m.push(c.zeta_m);
            t.unsprung_disp_m.push(c.zu_m);
            t.tire_force_n.push(c.fx_n);
            t.normal_load_n.push(c.fn_n);
            t.friction.push(c.mu);
            t.engine_friction_n_m.push(tr.f3_n_m);
        }
        let sample = *sensors.sample(tr);
        if k % every != 0 || tr.t_s < SWITCH_ON_S {
            continue;
        }
        let m = measurement(&sample);
        let e = obs.step(sample.t_s, &m);
        t_est.push(sample.t_s);
        let (c0, t0) = (e.corners[0], tr.corners[0]);
        samples.push(RoadSample {
            road_error_m: c0.road_m - t0.zeta_m,
            lift_off_flag: c0.validity.contains(Validity::LIFT_OFF),
            true_load_n: t0.fn_n,
            since_switch_on_s: sample.t_s - SWITCH_ON_S,
            not_converged: c0.validity.contains(Validity::NOT_CONVERGED),
            speed_m_s: tr.v_m_s,
        });
        for (i, c) in e.corners.iter().enumerate() {
            finite &= c.road_m.is_finite() && c.tire_force_n.is_finite() && c.friction.is_finite();
            est[i].push(*c);
        }
    }
    // The plant's static load (the μ mask and the baseline use the truth, not the observer's
    // possibly mismatched parameters).
    let static_load = sc.vehicle.params.static_load_n();
    let scores = (0..N)
        .map(|i| score_corner(&t_est, &est[i], &truth[i], static_load, SWITCH_ON_S))
        .collect();
    (scores, finite, samples)
}

fn print(label: &str, s: &CornerScore) {
    let g = |q| s.get(q);
    let road = g(Quantity::Road);
    let fx = g(Quantity::TireForce);
    let mu = g(Quantity::Friction);
    let conv = |q: Quantity| g(q).stats.convergence_s.map_or("never".into(), |c| format!("{c:.3}"));
    println!(
        "{label:<34} zeta {:>5.2} % (conv {} s)  Fx {:>5.2} % (conv {} s)  mu {:.4} (conv {} s, baseline {:.4}, ratio {:.2})  Fn {:.0} N  f3 {:.2} N·m",
        100.0 * road.stats.rmse / road.scale,
        conv(Quantity::Road),
        100.0 * fx.stats.rmse / fx.scale,
        conv(Quantity::TireForce),
        mu.stats.rmse,
        conv(Quantity::Friction),
        s.baseline_friction.rmse,
        mu.stats.rmse / s.baseline_friction.rmse,
        g(Quantity::NormalLoad).stats.rmse,
        g(Quantity::EngineFriction).stats.rmse,
    );
}

/// The convergence qualifier (a residual test, not a timer): (time from switch-on to its first
/// clearing, s; share of the later samples it flags).
fn qualifier_convergence(samples: &[RoadSample]) -> (Option<f64>, f64) {
    let first = samples.iter().position(|x| !x.not_converged);
    let Some(k) = first else { return (None, 1.0) };
    let later = &samples[k..];
    let flagged = later.iter().filter(|x| x.not_converged).count() as f64 / later.len() as f64;
    (Some(samples[k].since_switch_on_s), flagged)
}

fn rel(s: &CornerScore, q: Quantity) -> f64 {
    let x = s.get(q);
    x.stats.rmse / x.scale
}

const SEED: u64 = 2015;

/// Which of the targets a test asserts.
#[derive(Clone, Copy, PartialEq)]
enum Targets {
    /// ζ RMSE, convergence and the μ̂-vs-baseline ratio.
    RoadConvergenceRatio,
    /// μ RMSE and Fx RMSE.
    FrictionAndForce,
    /// All of them.
    All,
}

/// The targets on one scenario at 1 kHz with noise.
fn assert_paper_targets(scenario: Paper, targets: Targets) {
    let r = run(scenario, ObserverConfig::default(), 1e-3, SEED, scenario.duration_s());
    print(&format!("{scenario:?} 1 kHz"), &r.score);
    let s = &r.score;
    let (cleared, later) = qualifier_convergence(&r.samples);
    println!(
        "  convergence qualifier: cleared after {cleared:?} s, then flags {:.2} % of samples",
        100.0 * later
    );
    // The residual test starts unconverged (it needs evidence), clears within the issue's
    // 0.3 s and stays clear (measured: 0.12 s / 0.09 s, then 0 %; 1 % allows a few
    // excursions on another road).
    assert!(r.samples[0].not_converged, "converged before any evidence");
    assert!(cleared.is_some_and(|c| c <= 0.3), "qualifier cleared after {cleared:?} s");
    assert!(later <= 0.01, "qualifier flags {later} of the converged run");
    assert!(r.finite);
    // Targets of issue 4 (reached by an independent prototype).
    if targets != Targets::FrictionAndForce {
        // ζ RMSE ≤ 10 % of the profile's RMS.
        assert!(
            rel(s, Quantity::Road) <= 0.10,
            "zeta RMSE {} of profile RMS",
            rel(s, Quantity::Road)
        );
        // Convergence ≤ 0.3 s after switch-on (band: twice the RMSE target, held 1 s).
        for q in [Quantity::Road, Quantity::TireForce, Quantity::Friction] {
            let c = s.get(q).stats.convergence_s;
            assert!(c.is_some_and(|c| c <= 0.3), "{q:?} convergence {c:?} s");
        }
        // μ̂ RMSE ≤ 0.6 × the static-load baseline's.
        let ratio = s.get(Quantity::Friction).stats.rmse / s.baseline_friction.rmse;
        assert!(ratio <= 0.6, "mu RMSE / static-load baseline = {ratio}");
    }
    if targets != Targets::RoadConvergenceRatio {
        // μ RMSE ≤ 0.025 and Fx RMSE ≤ 5 % of the Fx range.
        let mu = s.get(Quantity::Friction).stats.rmse;
        assert!(mu <= 0.025, "mu RMSE {mu}");
        assert!(
            rel(s, Quantity::TireForce) <= 0.05,
            "Fx RMSE {} of range",
            rel(s, Quantity::TireForce)
        );
    }
}

#[test]
fn scenario_1_open_loop_acceleration_road_convergence_and_baseline_ratio() {
    assert_paper_targets(Paper::OpenLoopAcceleration, Targets::RoadConvergenceRatio);
}

#[test]
fn scenario_1_open_loop_acceleration_friction_and_force() {
    assert_paper_targets(Paper::OpenLoopAcceleration, Targets::FrictionAndForce);
}

#[test]
fn scenario_2_speed_control_dry_to_snow_meets_the_targets() {
    assert_paper_targets(Paper::SpeedControlDryToSnow, Targets::All);
}

#[test]
fn at_100_hz_the_observer_stays_stable_and_tracks_the_road() {
    // 10 s of scenario 1 (≈ 200 m of road, 900 samples at 100 Hz after switch-on) for the RMSE.
    let config = ObserverConfig { nominal_step_s: 1e-2, ..ObserverConfig::default() };
    let r = run(Paper::OpenLoopAcceleration, config, 1e-2, SEED, 10.0);
    print("OpenLoopAcceleration 100 Hz", &r.score);
    assert!(r.finite, "no divergence");
    // Issue target: 15 % of the profile RMS at 100 Hz.
    assert!(rel(&r.score, Quantity::Road) <= 0.15, "zeta {}", rel(&r.score, Quantity::Road));
}

/// Scenario 1 (whole run) with the observer's sprung mass scaled by `factor`; asserts the
/// issue's μ target for a ±10 % sprung-mass error.
fn assert_sprung_mass_mismatch_target(factor: f64) {
    let mut config = ObserverConfig::default();
    config.params.sprung_mass_kg *= factor;
    let scenario = Paper::OpenLoopAcceleration;
    let r = run(scenario, config, 1e-3, SEED, scenario.duration_s());
    print(&format!("ms x {factor}"), &r.score);
    assert!(r.finite);
    // Issue target with a ±10 % sprung-mass error: μ RMSE ≤ 0.03.
    let mu = r.score.get(Quantity::Friction).stats.rmse;
    assert!(mu <= 0.03, "ms x {factor}: mu RMSE {mu}");
}

#[test]
fn sprung_mass_ten_percent_low_keeps_mu_within_target() {
    assert_sprung_mass_mismatch_target(0.9);
}

#[test]
fn sprung_mass_ten_percent_high_keeps_mu_within_target() {
    assert_sprung_mass_mismatch_target(1.1);
}

/// Accelerometer mode, told the plant tire's damping ct (as it would be told the tire's data),
/// on a whole scenario.
fn accelerometer_config(scenario: Paper) -> ObserverConfig {
    ObserverConfig {
        mode: MeasurementMode::Accelerometers,
        tire_damping_n_s_per_m: scenario.load().vehicle.extras.tire_damping_n_s_per_m,
        ..ObserverConfig::default()
    }
}

/// ζ̂ RMSE relative to the profile RMS over the samples without the lift-off flag (the tire on
/// the road, where ζ is observable), and checks that the flag marks the lift-off and nothing
/// else: every sample with the tire off the road (true Fn = 0) is flagged, and a flagged sample
/// in contact has a true load below 10 % of the static load.
fn contact_road_error(r: &Run, static_load_n: f64) -> f64 {
    let s = &r.samples;
    let lifted = s.iter().filter(|x| x.true_load_n <= 0.0).count();
    let flagged = s.iter().filter(|x| x.lift_off_flag).count();
    for (k, x) in s.iter().enumerate() {
        assert!(x.true_load_n > 0.0 || x.lift_off_flag, "sample {k}: tire off, no flag");
        // The flag fires at F̂n < 5 % of static load (the floor); the accelerometer F̂n noise is
        // about 26 N, so a false alarm needs a true load below 10 % (≈ 370 N, > 7 σ above).
        assert!(
            !x.lift_off_flag || x.true_load_n < 0.1 * static_load_n,
            "sample {k}: flagged at a true load of {} N",
            x.true_load_n
        );
    }
    let contact: Vec<f64> = s.iter().filter(|x| !x.lift_off_flag).map(|x| x.road_error_m).collect();
    let rmse = (contact.iter().map(|e| e * e).sum::<f64>() / contact.len() as f64).sqrt();
    let rel = rmse / r.score.get(Quantity::Road).scale;
    println!(
        "  lift-off: {lifted} samples with the tire off, {flagged} flagged of {}; zeta in contact {:.2} %",
        s.len(),
        100.0 * rel
    );
    print_lift_off_budget(r);
    rel
}

/// Where the ζ̂ squared error of a run lies: with the tire truly off the road, in the first
/// [`LANDING_WINDOW_S`] after a true touchdown, elsewhere; and the lift-offs' durations and
/// the road travelled under the airborne tire.
fn print_lift_off_budget(r: &Run) {
    let s = &r.samples;
    let scale = r.score.get(Quantity::Road).scale;
    let (mut air, mut landing, mut other) = (0.0, 0.0, 0.0);
    let (mut n_air, mut n_landing) = (0usize, 0usize);
    let mut touchdown_s = f64::NEG_INFINITY;
    // (duration s, road travelled m) of each lift-off.
    let mut hops: Vec<(f64, f64)> = Vec::new();
    let mut start = None;
    let mut travelled = 0.0;
    let mut prev_s = f64::NAN;
    for x in s {
        let sq = x.road_error_m * x.road_error_m;
        if x.true_load_n <= 0.0 {
            air += sq;
            n_air += 1;
            if start.is_none() {
                start = Some(x.since_switch_on_s);
                travelled = 0.0;
            } else {
                travelled += x.speed_m_s * (x.since_switch_on_s - prev_s);
            }
            prev_s = x.since_switch_on_s;
            continue;
        }
        if let Some(t0) = start.take() {
            hops.push((
                x.since_switch_on_s - t0,
                travelled + x.speed_m_s * (x.since_switch_on_s - prev_s),
            ));
            touchdown_s = x.since_switch_on_s;
        }
        if x.since_switch_on_s - touchdown_s < LANDING_WINDOW_S {
            landing += sq;
            n_landing += 1;
        } else {
            other += sq;
        }
    }
    let total = air + landing + other;
    let n = s.len() as f64;
    let pct = |part: f64| 100.0 * part / total;
    let rel = |sum: f64, count: usize| 100.0 * (sum / count.max(1) as f64).sqrt() / scale;
    let n_other = s.len() - n_air - n_landing;
    println!(
        "  zeta whole run {:.2} %, truly in contact {:.2} %; squared error: airborne {:.1} % ({n_air} samples, RMS {:.2} %), 0–{:.0} ms after touchdown {:.1} % (RMS {:.2} %), elsewhere {:.1} % (RMS {:.2} %)",
        100.0 * (total / n).sqrt() / scale,
        100.0 * ((landing + other) / (n - n_air as f64)).sqrt() / scale,
        pct(air),
        rel(air, n_air),
        1e3 * LANDING_WINDOW_S,
        pct(landing),
        rel(landing, n_landing),
        pct(other),
        rel(other, n_other),
    );
    let median_max = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.last().map_or((f64::NAN, f64::NAN), |&max| (v[v.len() / 2], max))
    };
    let (dur_median, dur_max) = median_max(hops.iter().map(|h| h.0).collect());
    let (road_median, road_max) = median_max(hops.iter().map(|h| h.1).collect());
    println!(
        "  {} lift-offs: median {:.0} ms over {:.2} m of road, longest {:.0} ms, most road {:.2} m",
        hops.len(),
        1e3 * dur_median,
        road_median,
        1e3 * dur_max,
        road_max
    );
}

/// The re-acquisition window after a touchdown that the error budget separates, s.
const LANDING_WINDOW_S: f64 = 0.05;

/// Accelerometer mode against velocity mode on a whole scenario. Asserts the 2 % target where
/// ζ is observable (tire in contact); returns the whole-interval figure.
fn assert_accelerometer_target(scenario: Paper, seed: u64) -> f64 {
    let seconds = scenario.duration_s();
    let acc = run(scenario, accelerometer_config(scenario), 1e-3, seed, seconds);
    let vel = run(scenario, ObserverConfig::default(), 1e-3, seed, seconds);
    print(&format!("{scenario:?} accelerometers, seed {seed}"), &acc.score);
    print(&format!("{scenario:?} velocities, seed {seed}"), &vel.score);
    let static_load = scenario.load().vehicle.params.static_load_n();
    // Issue target with accelerometer inputs: 2 % of the profile RMS (in contact).
    let contact = contact_road_error(&acc, static_load);
    println!("  velocity mode:");
    print_lift_off_budget(&vel);
    assert!(contact <= 0.02, "seed {seed}: zeta in contact {contact}");
    // And it must be the better mode for ζ and F̂n (the point of using them).
    assert!(rel(&acc.score, Quantity::Road) < rel(&vel.score, Quantity::Road));
    let fn_rmse = |r: &Run| r.score.get(Quantity::NormalLoad).stats.rmse;
    assert!(fn_rmse(&acc) < 0.2 * fn_rmse(&vel), "Fn {} vs {}", fn_rmse(&acc), fn_rmse(&vel));
    rel(&acc.score, Quantity::Road)
}

#[test]
fn accelerometer_mode_reconstructs_the_road_within_two_percent_on_scenario_2() {
    let whole = assert_accelerometer_target(Paper::SpeedControlDryToSnow, SEED);
    // Scenario 2 has few lift-offs (0.5 % of samples): the whole interval meets 2 % too.
    assert!(whole <= 0.02, "zeta {whole}");
}

#[test]
fn accelerometer_mode_reconstructs_the_road_within_two_percent_in_contact_on_scenario_1() {
    let whole = assert_accelerometer_target(Paper::OpenLoopAcceleration, SEED);
    // The whole interval does not meet 2 %: 2.5 % of the samples have the tire off the road at
    // up to 40 m/s, where ζ is not observable; there ζ̂ is the causal conditional mean below
    // the contact bound (`observer::lift_off`), and those samples still hold 87 % of the
    // squared error. Measured 2.05 % (3.60 % with the held take-off value, 4.04 % before the
    // hold and the tire-damping lag); 2.3 % guards the gain against a regression.
    assert!(whole <= 0.023, "zeta over the whole run {whole}");
}

#[test]
fn accelerometer_mode_in_contact_on_other_seeds() {
    // Not tuned to seed 2015: three more roads and noise sequences of scenario 1.
    for seed in [1, 2, 3] {
        let whole = assert_accelerometer_target(Paper::OpenLoopAcceleration, seed);
        println!("  seed {seed}: zeta over the whole run {:.2} %", 100.0 * whole);
        // Measured 2.35 / 2.70 / 2.16 % (3.93 / 4.49 / 3.97 % with the held take-off value):
        // 3 % guards the lift-off estimate on roads it was not developed on.
        assert!(whole <= 0.03, "seed {seed}: zeta over the whole run {whole}");
    }
}

#[test]
fn accelerometer_mode_on_the_four_corner_car_meets_two_percent_over_the_whole_run() {
    // The quarter car (N = 1) drives the whole engine with a quarter of the mass, so scenario 1
    // takes it from 10 to 41 m/s and 2.5 % of its samples are airborne; the full car (the
    // product's configuration, and what CarSim simulated for the paper) ends at 15.7 m/s with
    // about 0.2 % airborne, as NOTES.md reports for class D. Whole run, every corner, no mask.
    let scenario = Paper::OpenLoopAcceleration;
    for seed in [SEED, 1, 2, 3] {
        let (scores, finite, _) = run_corners::<4>(
            scenario,
            accelerometer_config(scenario),
            1e-3,
            seed,
            scenario.duration_s(),
        );
        assert!(finite);
        for (name, s) in ["FL", "FR", "RL", "RR"].iter().zip(&scores) {
            print(&format!("4 corners accelerometers, seed {seed}, {name}"), s);
            // Issue target with accelerometer inputs: 2 % of the profile RMS.
            assert!(
                rel(s, Quantity::Road) <= 0.02,
                "seed {seed} {name}: zeta {}",
                rel(s, Quantity::Road)
            );
        }
    }
}

#[test]
fn four_corners_with_a_shared_engine_channel() {
    // Front-wheel drive (the plant's default): the engine channel sees Te − Σ Tw / N over the
    // four wheels; the rear wheels carry no drive torque in this scenario (no braking).
    let (scores, finite, _) =
        run_corners::<4>(Paper::OpenLoopAcceleration, ObserverConfig::default(), 1e-3, SEED, 10.0);
    assert!(finite);
    for (name, s) in ["FL", "FR", "RL", "RR"].iter().zip(&scores) {
        print(&format!("4 corners, {name}"), s);
        // Each corner is the quarter car's case: the same ζ target (10 % of the profile RMS).
        assert!(rel(s, Quantity::Road) <= 0.10, "{name}: zeta {}", rel(s, Quantity::Road));
    }
    for s in &scores[..2] {
        // The driven corners: μ̂ must beat the static-load baseline as in the quarter car.
        let ratio = s.get(Quantity::Friction).stats.rmse / s.baseline_friction.rmse;
        assert!(ratio <= 0.6, "driven corner mu / baseline = {ratio}");
    }
    // The shared engine channel works as in the quarter car: f̂3 no more than 25 % worse (it sums
    // four noisy wheel-torque signals instead of one).
    let quarter = run(Paper::OpenLoopAcceleration, ObserverConfig::default(), 1e-3, SEED, 10.0);
    let f3_4 = scores[0].get(Quantity::EngineFriction).stats.rmse;
    let f3_1 = quarter.score.get(Quantity::EngineFriction).stats.rmse;
    assert!(f3_4 <= 1.25 * f3_1, "f3 RMSE 4 corners {f3_4} vs quarter car {f3_1}");
}

#[test]
fn printed_gains_do_not_transfer() {
    // Eq. (16–18) gains as printed in Section IV-A (tuned for Table I and the garbled z4, z5).
    let printed = ChannelGains {
        road: StaGains { k1: 0.009, k2: 0.018, k3: 8.0 },
        tire: StaGains { k1: 10.0, k2: 60.0, k3: 25.0 },
        engine: StaGains { k1: 3.0, k2: 20.0, k3: 10.0 },
    };
    let default = run(Paper::OpenLoopAcceleration, ObserverConfig::default(), 1e-3, SEED, 10.0);
    for disc in [Discretization::ExplicitEuler, Discretization::Implicit] {
        let config =
            ObserverConfig { gains: printed, discretization: disc, ..ObserverConfig::default() };
        let r = run(Paper::OpenLoopAcceleration, config, 1e-3, SEED, 10.0);
        print(&format!("printed gains, {disc:?}"), &r.score);
        let (cleared, later) = qualifier_convergence(&r.samples);
        println!("  convergence qualifier: cleared after {cleared:?} s, then flags {later:.3}");
        // Not a timer: with these gains ζ̂ is off by a third of the profile and the residual
        // test keeps saying so (measured: never cleared / 99.2 % of the samples flagged).
        assert!(later >= 0.9, "{disc:?}: qualifier flags only {later} of a wrong estimate");
        let mu = r.score.get(Quantity::Friction).stats.rmse;
        let mu_default = default.score.get(Quantity::Friction).stats.rmse;
        // "Do not transfer": μ at least twice as wrong as with the default gains (or diverged).
        assert!(
            !r.finite || mu.is_nan() || mu >= 2.0 * mu_default,
            "{disc:?}: mu {mu} vs default {mu_default}"
        );
    }
}
