//! Proof that an observer step allocates nothing: the test binary's counting global allocator
//! (`common/counting_alloc.rs`) counts the calling thread's allocations.

use roadmu::dynamics::observer::{
    CornerObserver, Measurement, MeasurementMode, ObserverConfig, VehicleObserver,
};

use crate::common::counting_alloc::allocations;

fn measurement<const N: usize>(k: usize) -> Measurement<N> {
    let t = k as f64 * 1e-3;
    let mut m = Measurement::<N> {
        vehicle_speed_m_s: 20.0,
        engine_speed_rad_s: 250.0,
        engine_torque_n_m: 150.0,
        gear_ratio: 4.0,
        ..Default::default()
    };
    for c in m.corners.iter_mut() {
        c.sprung_disp_m = 0.01 * (8.0 * t).sin();
        c.sprung_vel_m_s = 0.08 * (8.0 * t).cos();
        c.unsprung_vel_m_s = 0.3 * (60.0 * t).cos();
        c.sprung_accel_m_s2 = -0.64 * (8.0 * t).sin();
        c.unsprung_accel_m_s2 = -18.0 * (60.0 * t).sin();
        c.wheel_speed_rad_s = 20.1 / 0.33;
        c.wheel_torque_n_m = 500.0;
    }
    m
}

#[test]
fn a_step_allocates_nothing() {
    let accel =
        ObserverConfig { mode: MeasurementMode::Accelerometers, ..ObserverConfig::default() };
    let mut one = CornerObserver::new(ObserverConfig::default()).unwrap();
    let mut four = VehicleObserver::new(accel).unwrap();
    let inputs1: Vec<Measurement<1>> = (0..2000).map(measurement::<1>).collect();
    let inputs4: Vec<Measurement<4>> = (0..2000).map(measurement::<4>).collect();
    let mut bad = inputs1[10];
    bad.corners[0].wheel_speed_rad_s = f64::NAN;
    let before = allocations();
    let mut sink = 0.0;
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        // Includes the first (initialising) step, a jittered step (re-discretization), a fault
        // and the re-initialisation after it.
        let t = if k == 500 { t + 3e-4 } else { t };
        let m = if k == 1000 { &bad } else { &inputs1[k] };
        sink += one.step(t, m).corners[0].friction;
        sink += four.step(t, &inputs4[k]).corners[3].road_m;
        if k == 1500 {
            one.reset();
        }
    }
    let after = allocations();
    assert!(sink.is_finite());
    assert_eq!(after - before, 0, "observer steps allocated {} times", after - before);
}
