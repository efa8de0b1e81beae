//! Times `VehicleObserver::step` on a measurement sequence given as a CSV file, and writes the
//! estimates and the designed matrices, so that `benches/compare.py` can run a NumPy reference
//! of the same equations on the same inputs and check that it gives the same estimates.
//!
//!     cargo run --release --example observer_steps -- meas.csv --repeats 5 \
//!         --estimates est.csv --design design.json
//!
//! Input: a header line, then one row per sample with 29 columns:
//! `t_s, v_m_s, omega_e_rad_s, engine_torque_n_m, gear_ratio`, then for FL, FR, RL, RR
//! `zs_m, zs_dot_m_s, zu_dot_m_s, omega_rad_s, wheel_torque_n_m, fa_n` (the default velocity
//! measurement mode). Only the step loop is timed (inputs parsed beforehand, estimates stored in
//! a preallocated vector); each repeat starts from a fresh observer. Prints one line
//! `steps=<n> repeats=<r> median_ns_per_step=<x> min_ns_per_step=<y>` on stdout.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use roadmu::dynamics::model::QuarterCarModel;
use roadmu::dynamics::observer::lipschitz::S1Observer;
use roadmu::dynamics::observer::{Estimate, Measurement, ObserverConfig, VehicleObserver};

const COLUMNS: usize = 5 + 4 * 6;

fn parse(path: &str) -> Result<Vec<(f64, Measurement<4>)>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{path}:{}: expected {COLUMNS} numbers", n + 1))?;
        if v.len() != COLUMNS {
            bail!("{path}:{}: {} columns, expected {COLUMNS}", n + 1, v.len());
        }
        let mut m = Measurement::<4> {
            vehicle_speed_m_s: v[1],
            engine_speed_rad_s: v[2],
            engine_torque_n_m: v[3],
            gear_ratio: v[4],
            ..Default::default()
        };
        for (i, c) in m.corners.iter_mut().enumerate() {
            let o = 5 + 6 * i;
            c.sprung_disp_m = v[o];
            c.sprung_vel_m_s = v[o + 1];
            c.unsprung_vel_m_s = v[o + 2];
            c.wheel_speed_rad_s = v[o + 3];
            c.wheel_torque_n_m = v[o + 4];
            c.actuator_force_n = v[o + 5];
        }
        rows.push((v[0], m));
    }
    Ok(rows)
}

fn matrix<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> String {
    let rows: Vec<String> = (0..R)
        .map(|r| {
            let cols: Vec<String> = (0..C).map(|c| format!("{:?}", m[(r, c)])).collect();
            format!("[{}]", cols.join(","))
        })
        .collect();
    format!("[{}]", rows.join(","))
}

/// Everything the NumPy reference needs that the design step (pole placement, matrix
/// exponential) produces, plus the parameters the step uses.
fn design_json(config: &ObserverConfig) -> Result<String> {
    let model = QuarterCarModel::new(config.params);
    let s1 = S1Observer::new(&model, &config.s1, false, config.nominal_step_s)?;
    let p = &config.params;
    let q = &config.qualifiers;
    let g = &config.gains;
    let gains = |s: &roadmu::dynamics::observer::super_twisting::StaGains| {
        format!("[{:?},{:?},{:?}]", s.k1, s.k2, s.k3)
    };
    let m = &config.mass;
    // The step equations of the NumPy reference assume these variants (the defaults).
    let variants = format!(
        "{:?}/{:?}/{:?}/{:?}/{:?}",
        config.mode, config.road_channel, config.tire_channel, config.hold, config.discretization
    );
    let mut j = String::from("{");
    let _ = write!(
        j,
        "\"h_s\":{:?},\"a2\":{},\"g1\":{},\"z2_from_y\":{},\"gain\":{},\"phi\":{},\"gamma0\":{},\
         \"gamma1\":{},\
         \"road_gains\":{},\"tire_gains\":{},\"engine_gains\":{},\
         \"sprung_mass_kg\":{:?},\"unsprung_mass_kg\":{:?},\"spring_stiffness_n_per_m\":{:?},\
         \"spring_cubic_n_per_m3\":{:?},\"damping_n_s_per_m\":{:?},\"damping_sqrt\":{:?},\
         \"wheel_radius_m\":{:?},\"wheel_inertia_kg_m2\":{:?},\"engine_inertia_kg_m2\":{:?},\
         \"tire_stiffness_n_per_m\":{:?},\"gravity_m_s2\":{:?},\"rolling_resistance\":{:?},\
         \"gear_ratio\":{:?},\"load_floor_fraction\":{:?},\
         \"max_abs_friction\":{:?},\"max_abs_road_m\":{:?},\"min_speed_m_s\":{:?},\
         \"report_ahead_steps\":{:?},\"ratio_ahead_steps\":{:?},\
         \"mass_enabled\":{},\"mass_filter_rad_s\":{:?},\"mass_forgetting_s\":{:?},\
         \"mass_prior_weight\":{:?},\"mass_min_accel_m_s2\":{:?},\"mass_max_relative_change\":{:?},\
         \"variants\":{:?}",
        config.nominal_step_s,
        matrix(&model.a2),
        matrix(&model.g1),
        matrix(&model.z2_from_y),
        matrix(&s1.gain),
        matrix(&s1.disc.phi),
        matrix(&s1.disc.gamma0),
        matrix(&s1.disc.gamma1),
        gains(&g.road),
        gains(&g.tire),
        gains(&g.engine),
        p.sprung_mass_kg,
        p.unsprung_mass_kg,
        p.spring_stiffness_n_per_m,
        p.spring_cubic_n_per_m3,
        p.damping_n_s_per_m,
        p.damping_sqrt_n_per_sqrt_m_s,
        p.wheel_radius_m,
        p.wheel_inertia_kg_m2,
        p.engine_inertia_kg_m2,
        p.tire_stiffness_n_per_m,
        p.gravity_m_s2,
        p.rolling_resistance,
        p.gear_ratio,
        q.load_floor_fraction,
        q.max_abs_friction,
        q.max_abs_road_m,
        q.min_speed_m_s,
        config.report_ahead_steps,
        config.ratio_ahead_steps,
        m.enabled,
        m.filter_rad_s,
        m.forgetting_s,
        m.prior_weight_m2_s3,
        m.min_accel_m_s2,
        m.max_relative_change,
        variants,
    );
    j.push('}');
    Ok(j)
}

fn estimates_csv(est: &[Estimate<4>]) -> String {
    let mut s = String::from("t_s");
    for c in ["FL", "FR", "RL", "RR"] {
        let _ = write!(s, ",{c}_road_m,{c}_zu_m,{c}_fx_n,{c}_fn_n,{c}_mu");
    }
    s.push_str(",f3_n_m\n");
    for e in est {
        let _ = write!(s, "{:?}", e.t_s);
        for c in &e.corners {
            let _ = write!(
                s,
                ",{:?},{:?},{:?},{:?},{:?}",
                c.road_m, c.unsprung_disp_m, c.tire_force_n, c.normal_load_n, c.friction
            );
        }
        let _ = writeln!(s, ",{:?}", e.corners[0].engine_friction_n_m);
    }
    s
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let (mut input, mut repeats, mut est_out, mut design_out) = (None, 5usize, None, None);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--repeats" => repeats = args.next().context("--repeats N")?.parse()?,
            "--estimates" => est_out = Some(args.next().context("--estimates FILE")?),
            "--design" => design_out = Some(args.next().context("--design FILE")?),
            _ if input.is_none() => input = Some(a),
            _ => bail!("unexpected argument {a}"),
        }
    }
    let input = input
        .context("usage: observer_steps MEAS.csv [--repeats N] [--estimates F] [--design F]")?;
    let rows = parse(&input)?;
    if rows.is_empty() || repeats == 0 {
        bail!("{input}: no rows (or --repeats 0)");
    }
    let config = ObserverConfig::default();
    if let Some(path) = design_out {
        std::fs::write(&path, design_json(&config)?).with_context(|| format!("writing {path}"))?;
    }
    let fresh = VehicleObserver::new(config)?;
    let mut est = vec![Estimate::<4>::default(); rows.len()];
    let mut per_step = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        // A fresh observer each repeat: reset() keeps what the mass estimate has learnt, so
        // the estimates of a second pass would differ from the first's.
        let mut obs = fresh.clone();
        let t0 = Instant::now();
        for (slot, (t, m)) in est.iter_mut().zip(&rows) {
            *slot = obs.step(*t, std::hint::black_box(m));
        }
        per_step.push(t0.elapsed().as_secs_f64() * 1e9 / rows.len() as f64);
    }
    std::hint::black_box(&est);
    if let Some(path) = est_out {
        std::fs::write(&path, estimates_csv(&est)).with_context(|| format!("writing {path}"))?;
    }
    per_step.sort_by(f64::total_cmp);
    println!(
        "steps={} repeats={} median_ns_per_step={:.1} min_ns_per_step={:.1}",
        rows.len(),
        repeats,
        per_step[repeats / 2],
        per_step[0]
    );
    Ok(())
}
