//! The integrated quarter-vehicle model, eq. (9), and its transformation into the subsystems
//! S1 (no unknown inputs) and S2 (unknown inputs), eq. (11–14).
//!
//! Every matrix is derived here from [`QuarterCarParams`]; none is copied from the paper, whose
//! printed matrices are garbled (see `../shared/paper/NOTES.md`). The tests re-derive the
//! structure numerically.
//!
//! Model (coordinates about static equilibrium, d = zs − zu, Δv = żs − żu, M = ms + mu):
//!
//! * ms·z̈s = −ks·d − bs·Δv − Ψ + Fa,  Ψ = ksnl·d³ + bsnl·√|Δv|·sign(Δv)   (eq. 1–2; the damper
//!   opposes the relative motion, the printed sign of eq. (1) is the other way round)
//! * mu·z̈u =  ks·d + bs·Δv + Ψ − Fa − kr·(zu − ζ)
//! * Fn = M·g − kr·(zu − ζ)                                                   (eq. 4)
//! * M·v̇ = Fx − Cr·Fn,  J·ω̇r = −r·Fx + Tw,  vr = r·ωr − v                    (eq. 5–6)
//! * Je·ω̇e = Te − Tw/N + f3                                                  (eq. 7, 10)
//!
//! Optional tire damping ct (not in the paper; [`QuarterCarModel::with_tire_damping`]): the
//! tire force becomes Fn = M·g − kr·(zu − ζ) − ct·(żu − ζ̇). The road then enters through
//! ζe = ζ + τ·ζ̇ with τ = ct/kr (the "effective road" of the tire spring-damper), which is taken
//! as the unknown input f1 in place of ζ, and Fn = M·g − kr·(zu − ζe) − ct·żu; the ct·żu part
//! goes into A (rows żu and vr). In z coordinates ż4 = −zu + ζe − τ·żu with
//! żu = (kr·z4 − ms·żs)/mu, so A3's first row gains τ·ms/mu on żs and A4 the entry −τ·kr/mu;
//! A1, A2 (the S1 subsystem) do not change. ζ is recovered from ζe by the first-order lag
//! τ·ζ̇ + ζ = ζe. With ct = 0 (the default) everything is the paper's model.
//!
//! Transformation z = S·x with p = ms·żs + mu·żu (eq. 11, corrected):
//! z1 = [zu, zs, żs], z4 = p/kr, z5 = (Cr·J·p − M·J·vr)/(M·r² + J), z6 = Je·ωe, so that
//! ż4 = −zu + ζ, ż5 = Γ22 + Fx, ż6 = Te − Tw/N + f3 (the unknown inputs enter S2 through E22 = I).
//!
//! Outputs: y = C·x = [zs, żs, żu, vr, ωe]. In z coordinates y = C̄·z with C̄ = C·S⁻¹ =
//! [[C1, 0], [C21, C2]]: y1 = [zs, żs] = C1·z1 and y2 = [żu, vr, ωe] = C21·z1 + C2·z2. The paper
//! prints a 2×3 C1 and a diagonal C2 with garbled entries; since every component of z2 is a
//! linear function of y, the observer uses z2 = T·y directly (eq. 21's C2⁻¹·y2).

use nalgebra::{Matrix2x3, Matrix3, SMatrix, Vector3, Vector5, Vector6};

use crate::dynamics::params::QuarterCarParams;

/// 6×6 matrix (state space).
pub type Matrix6 = SMatrix<f64, 6, 6>;
/// 6×3 matrix (unknown-input distribution E).
pub type Matrix6x3 = SMatrix<f64, 6, 3>;
/// 5×6 matrix (output matrix C).
pub type Matrix5x6 = SMatrix<f64, 5, 6>;
/// 3×5 matrix (z2 from the outputs).
pub type Matrix3x5 = SMatrix<f64, 3, 5>;

/// The known inputs u of one corner: Fa, Tw, Te and the gear ratio N (eq. 9).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KnownInputs {
    /// Fa: active suspension force, N (0 for a passive suspension).
    pub actuator_force_n: f64,
    /// Tw: driving (+) or braking (−) torque at the wheel, N·m.
    pub wheel_torque_n_m: f64,
    /// Te: engine combustion torque, N·m.
    pub engine_torque_n_m: f64,
    /// N: overall gear ratio between engine and wheel, 1.
    pub gear_ratio: f64,
}

/// The unknown inputs f of eq. (10).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UnknownInputs {
    /// f1 = ζ: road profile height, m.
    pub road_m: f64,
    /// f2 = Fx: longitudinal tire force, N.
    pub tire_force_n: f64,
    /// f3 = Tfric − ΔTengine: engine friction and driveline uncertainty, N·m.
    pub engine_friction_n_m: f64,
}

impl UnknownInputs {
    /// f as a vector [ζ, Fx, f3].
    pub fn as_vector(&self) -> Vector3<f64> {
        Vector3::new(self.road_m, self.tire_force_n, self.engine_friction_n_m)
    }
}

/// All matrices of eq. (9) and (11–14) for one parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct QuarterCarModel {
    /// The parameters everything below is derived from.
    pub params: QuarterCarParams,
    /// A of eq. (9).
    pub a: Matrix6,
    /// G of eq. (9): distribution of the suspension nonlinearity Ψ.
    pub g: Vector6<f64>,
    /// E of eq. (9): distribution of the unknown inputs f.
    pub e: Matrix6x3,
    /// C of eq. (9).
    pub c: Matrix5x6,
    /// S of eq. (11), corrected.
    pub s: Matrix6,
    /// S⁻¹.
    pub s_inv: Matrix6,
    /// A1 = (S·A·S⁻¹)[z1, z1].
    pub a1: Matrix3<f64>,
    /// A2 = (S·A·S⁻¹)[z1, z2].
    pub a2: Matrix3<f64>,
    /// A3 = (S·A·S⁻¹)[z2, z1]; first row [−1, 0, 0], the rest zero.
    pub a3: Matrix3<f64>,
    /// A4 = (S·A·S⁻¹)[z2, z2]; zero.
    pub a4: Matrix3<f64>,
    /// G1 = (S·G)[z1]; (S·G)[z2] is zero.
    pub g1: Vector3<f64>,
    /// C1: y1 = [zs, żs] = C1·z1.
    pub c1: Matrix2x3<f64>,
    /// C21: the z1 part of y2 = [żu, vr, ωe].
    pub c21: Matrix3<f64>,
    /// C2: the z2 part of y2; invertible.
    pub c2: Matrix3<f64>,
    /// T: z2 = T·y (the rows of S for z2, which do not involve the unmeasured zu).
    pub z2_from_y: Matrix3x5,
    /// Γ22 = gamma22_per_torque·Tw + gamma22_offset: −M·r/(M·r² + J), 1/m.
    pub gamma22_per_torque: f64,
    /// −Cr·M·J·g/(M·r² + J), N.
    pub gamma22_offset_n: f64,
    /// ct: tire vertical damping, N·s/m (0: the paper's model; module docs).
    pub tire_damping_n_s_per_m: f64,
}

impl QuarterCarModel {
    /// Derive every matrix from the parameters. The parameters must be physical (positive
    /// masses, stiffnesses, radius, inertias); the shell's configuration validation ensures it.
    pub fn new(params: QuarterCarParams) -> Self {
        Self::with_tire_damping(params, 0.0)
    }

    /// The model with tire damping ct ≥ 0, N·s/m: the unknown input f1 is then the effective
    /// road ζe = ζ + (ct/kr)·ζ̇ (module docs).
    pub fn with_tire_damping(params: QuarterCarParams, tire_damping_n_s_per_m: f64) -> Self {
        let p = &params;
        let ct = tire_damping_n_s_per_m;
        let ms = p.sprung_mass_kg;
        let mu = p.unsprung_mass_kg;
        let m = p.quarter_mass_kg();
        let ks = p.spring_stiffness_n_per_m;
        let bs = p.damping_n_s_per_m;
        let kr = p.tire_stiffness_n_per_m;
        let r = p.wheel_radius_m;
        let j = p.wheel_inertia_kg_m2;
        let cr = p.rolling_resistance;
        let je = p.engine_inertia_kg_m2;
        // State order x = [zu, zs, żs, żu, vr, ωe].
        let mut a = Matrix6::zeros();
        a[(0, 3)] = 1.0; // d zu / dt = żu
        a[(1, 2)] = 1.0; // d zs / dt = żs
        a[(2, 0)] = ks / ms;
        a[(2, 1)] = -ks / ms;
        a[(2, 2)] = -bs / ms;
        a[(2, 3)] = bs / ms;
        a[(3, 0)] = -(kr + ks) / mu;
        a[(3, 1)] = ks / mu;
        a[(3, 2)] = bs / mu;
        a[(3, 3)] = -(bs + ct) / mu;
        // v̇r = r·ω̇r − v̇ = r(−r·Fx + Tw)/J − (Fx − Cr·Fn)/M with Fn = M·g − kr(zu − ζe) − ct·żu.
        a[(4, 0)] = -cr * kr / m;
        a[(4, 3)] = -cr * ct / m;
        let g = Vector6::new(0.0, 0.0, -1.0 / ms, 1.0 / mu, 0.0, 0.0);
        let mut e = Matrix6x3::zeros();
        e[(3, 0)] = kr / mu;
        e[(4, 0)] = cr * kr / m;
        e[(4, 1)] = -(r * r * m + j) / (j * m);
        e[(5, 2)] = 1.0 / je;
        let mut c = Matrix5x6::zeros();
        for i in 0..5 {
            c[(i, i + 1)] = 1.0;
        }
        let den = m * r * r + j;
        let mut s = Matrix6::identity();
        s[(3, 2)] = ms / kr;
        s[(3, 3)] = mu / kr;
        s[(4, 4)] = -m * j / den;
        s[(4, 2)] = cr * j * ms / den;
        s[(4, 3)] = cr * j * mu / den;
        s[(5, 5)] = je;
        // S is block lower triangular with an invertible lower-right block; the inverse exists
        // for every physical parameter set.
        let s_inv = s.try_inverse().unwrap_or_else(Matrix6::identity);
        let at = s * a * s_inv;
        let sg = s * g;
        let ct = c * s_inv;
        let a1 = at.fixed_view::<3, 3>(0, 0).into_owned();
        let a2 = at.fixed_view::<3, 3>(0, 3).into_owned();
        let a3 = at.fixed_view::<3, 3>(3, 0).into_owned();
        let a4 = at.fixed_view::<3, 3>(3, 3).into_owned();
        let g1 = sg.fixed_rows::<3>(0).into_owned();
        let c1 = ct.fixed_view::<2, 3>(0, 0).into_owned();
        let c21 = ct.fixed_view::<3, 3>(2, 0).into_owned();
        let c2 = ct.fixed_view::<3, 3>(2, 3).into_owned();
        let z2_from_y = s.fixed_view::<3, 5>(3, 1).into_owned();
        Self {
            params,
            a,
            g,
            e,
            c,
            s,
            s_inv,
            a1,
            a2,
            a3,
            a4,
            g1,
            c1,
            c21,
            c2,
            z2_from_y,
            gamma22_per_torque: -m * r / den,
            gamma22_offset_n: -cr * m * j * p.gravity_m_s2 / den,
            tire_damping_n_s_per_m,
        }
    }

    /// Ψ: the suspension nonlinearity for deflection d = zs − zu (m) and deflection rate
    /// Δv = żs − żu (m/s), N (eq. 1 with the physical damper sign).
    pub fn psi(&self, deflection_m: f64, deflection_rate_m_s: f64) -> f64 {
        let p = &self.params;
        p.spring_cubic_n_per_m3 * deflection_m.powi(3)
            + p.damping_sqrt_n_per_sqrt_m_s
                * deflection_rate_m_s.abs().sqrt()
                * deflection_rate_m_s.signum()
    }

    /// Γ(u) of eq. (9) (includes the constant Cr·g term b51).
    pub fn gamma(&self, u: &KnownInputs) -> Vector6<f64> {
        let p = &self.params;
        Vector6::new(
            0.0,
            0.0,
            u.actuator_force_n / p.sprung_mass_kg,
            -u.actuator_force_n / p.unsprung_mass_kg,
            p.rolling_resistance * p.gravity_m_s2
                + p.wheel_radius_m * u.wheel_torque_n_m / p.wheel_inertia_kg_m2,
            (u.engine_torque_n_m - u.wheel_torque_n_m / u.gear_ratio) / p.engine_inertia_kg_m2,
        )
    }

    /// Γ1(u) = (S·Γ)[z1] = [0, 0, Fa/ms].
    pub fn gamma1(&self, u: &KnownInputs) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, u.actuator_force_n / self.params.sprung_mass_kg)
    }

    /// Γ22(Tw) = −(M·r·Tw + Cr·M·J·g)/(M·r² + J), N: the known part of ż5.
    pub fn gamma22(&self, wheel_torque_n_m: f64) -> f64 {
        self.gamma22_per_torque * wheel_torque_n_m + self.gamma22_offset_n
    }

    /// Γ2(u) = (S·Γ)[z2] = [0, Γ22, Te − Tw/N].
    pub fn gamma2(&self, u: &KnownInputs) -> Vector3<f64> {
        Vector3::new(
            0.0,
            self.gamma22(u.wheel_torque_n_m),
            u.engine_torque_n_m - u.wheel_torque_n_m / u.gear_ratio,
        )
    }

    /// ẋ of eq. (9).
    pub fn derivative(&self, x: &Vector6<f64>, u: &KnownInputs, f: &UnknownInputs) -> Vector6<f64> {
        let psi = self.psi(x[1] - x[0], x[2] - x[3]);
        self.a * x + self.gamma(u) + self.g * psi + self.e * f.as_vector()
    }

    /// ż of eq. (12–13), evaluated in z coordinates (Ψ uses x = S⁻¹·z).
    pub fn transformed_derivative(
        &self,
        z: &Vector6<f64>,
        u: &KnownInputs,
        f: &UnknownInputs,
    ) -> Vector6<f64> {
        let x = self.s_inv * z;
        let psi = self.psi(x[1] - x[0], x[2] - x[3]);
        let z1 = z.fixed_rows::<3>(0).into_owned();
        let z2 = z.fixed_rows::<3>(3).into_owned();
        let dz1 = self.a1 * z1 + self.a2 * z2 + self.gamma1(u) + self.g1 * psi;
        let dz2 = self.a3 * z1 + self.a4 * z2 + self.gamma2(u) + f.as_vector();
        Vector6::new(dz1[0], dz1[1], dz1[2], dz2[0], dz2[1], dz2[2])
    }

    /// y = C·x.
    pub fn output(&self, x: &Vector6<f64>) -> Vector5<f64> {
        self.c * x
    }

    /// z2 = T·y: the S2 states computed from the measured outputs.
    pub fn z2_from_outputs(&self, y: &Vector5<f64>) -> Vector3<f64> {
        self.z2_from_y * y
    }

    /// τ = ct/kr: the time constant of the effective road ζe = ζ + τ·ζ̇, s (0 without tire
    /// damping).
    pub fn tire_time_constant_s(&self) -> f64 {
        self.tire_damping_n_s_per_m / self.params.tire_stiffness_n_per_m
    }

    /// Fn = M·g − kr·(zu − ζ), eq. (4), N (without tire damping).
    pub fn vertical_load_n(&self, unsprung_disp_m: f64, road_m: f64) -> f64 {
        self.params.static_load_n()
            - self.params.tire_stiffness_n_per_m * (unsprung_disp_m - road_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift64*) for test inputs.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * u
        }
    }

    fn random_case(rng: &mut Rng) -> (Vector6<f64>, KnownInputs, UnknownInputs) {
        let x = Vector6::new(
            rng.uniform(-0.05, 0.05),
            rng.uniform(-0.1, 0.1),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(50.0, 600.0),
        );
        let u = KnownInputs {
            actuator_force_n: rng.uniform(-500.0, 500.0),
            wheel_torque_n_m: rng.uniform(-1500.0, 1500.0),
            engine_torque_n_m: rng.uniform(-50.0, 300.0),
            gear_ratio: rng.uniform(2.5, 15.0),
        };
        let f = UnknownInputs {
            road_m: rng.uniform(-0.1, 0.1),
            tire_force_n: rng.uniform(-4000.0, 4000.0),
            engine_friction_n_m: rng.uniform(-40.0, 5.0),
        };
        (x, u, f)
    }

    /// The physics of the module docs, written out independently of the matrices.
    fn physics_derivative(
        p: &QuarterCarParams,
        x: &Vector6<f64>,
        u: &KnownInputs,
        f: &UnknownInputs,
    ) -> Vector6<f64> {
        damped_physics_derivative(p, 0.0, 0.0, x, u, f)
    }

    /// The same with tire damping ct and road rate ζ̇: Fn = M·g − kr·(zu − ζ) − ct·(żu − ζ̇),
    /// with f.road_m = ζ (not ζe).
    fn damped_physics_derivative(
        p: &QuarterCarParams,
        ct: f64,
        road_rate_m_s: f64,
        x: &Vector6<f64>,
        u: &KnownInputs,
        f: &UnknownInputs,
    ) -> Vector6<f64> {
        let (zu, zs, vs, vu, _vr, _we) = (x[0], x[1], x[2], x[3], x[4], x[5]);
        let d = zs - zu;
        let dv = vs - vu;
        let psi = p.spring_cubic_n_per_m3 * d * d * d
            + p.damping_sqrt_n_per_sqrt_m_s * dv.abs().sqrt() * dv.signum();
        let susp =
            -p.spring_stiffness_n_per_m * d - p.damping_n_s_per_m * dv - psi + u.actuator_force_n;
        let tire = -p.tire_stiffness_n_per_m * (zu - f.road_m) - ct * (vu - road_rate_m_s);
        let fn_n = p.static_load_n() + tire;
        let acc_s = susp / p.sprung_mass_kg;
        let acc_u = (-susp + tire) / p.unsprung_mass_kg;
        let v_dot = (f.tire_force_n - p.rolling_resistance * fn_n) / p.quarter_mass_kg();
        let wr_dot =
            (-p.wheel_radius_m * f.tire_force_n + u.wheel_torque_n_m) / p.wheel_inertia_kg_m2;
        let vr_dot = p.wheel_radius_m * wr_dot - v_dot;
        let we_dot = (u.engine_torque_n_m - u.wheel_torque_n_m / u.gear_ratio
            + f.engine_friction_n_m)
            / p.engine_inertia_kg_m2;
        Vector6::new(vu, vs, acc_s, acc_u, vr_dot, we_dot)
    }

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn eq9_matrices_reproduce_the_physics() {
        let p = QuarterCarParams::default();
        let model = QuarterCarModel::new(p);
        let mut rng = Rng(0x1234_5678);
        for _ in 0..200 {
            let (x, u, f) = random_case(&mut rng);
            let a = model.derivative(&x, &u, &f);
            let b = physics_derivative(&p, &x, &u, &f);
            for i in 0..6 {
                // Same arithmetic in a different order: round-off relative to the magnitudes.
                assert!(rel_err(a[i], b[i]) < 1e-11, "row {i}: {} vs {}", a[i], b[i]);
            }
        }
    }

    /// ct = 100 N·s/m (the plant's default tire damping) and a random ζ̇.
    const CT: f64 = 100.0;

    #[test]
    fn tire_damping_enters_as_the_effective_road() {
        let p = QuarterCarParams::default();
        let model = QuarterCarModel::with_tire_damping(p, CT);
        let tau = model.tire_time_constant_s();
        assert!((tau - CT / p.tire_stiffness_n_per_m).abs() < 1e-18);
        let mut rng = Rng(0x7e57);
        for _ in 0..200 {
            let (x, u, f) = random_case(&mut rng);
            let road_rate = rng.uniform(-3.0, 3.0);
            let fe = UnknownInputs { road_m: f.road_m + tau * road_rate, ..f };
            let a = model.derivative(&x, &u, &fe);
            let b = damped_physics_derivative(&p, CT, road_rate, &x, &u, &f);
            for i in 0..6 {
                // Same arithmetic in a different order: round-off relative to the magnitudes.
                assert!(rel_err(a[i], b[i]) < 1e-11, "row {i}: {} vs {}", a[i], b[i]);
            }
            // The S2 identities with damping: ż4 = −zu + ζe − τ·żu.
            let dz = model.s * a;
            assert!(rel_err(dz[3], -x[0] + fe.road_m - tau * x[3]) < 1e-11, "ż4");
            let z = model.s * x;
            let lhs = model.transformed_derivative(&z, &u, &fe);
            for i in 0..6 {
                // Round-off relative to the largest term, as without damping.
                assert!(rel_err(lhs[i], dz[i]) < 1e-10, "row {i}: {} vs {}", lhs[i], dz[i]);
            }
        }
        // Only A3's first row and A4[0,0] change; the S1 blocks are the undamped ones.
        let (ms, mu, kr) = (p.sprung_mass_kg, p.unsprung_mass_kg, p.tire_stiffness_n_per_m);
        let undamped = QuarterCarModel::new(p);
        let tol = 1e-9; // round-off of S·A·S⁻¹ with entries up to kr/mu ≈ 5e3
        let want_a3 = Matrix3::new(-1.0, 0.0, tau * ms / mu, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut want_a4 = Matrix3::zeros();
        want_a4[(0, 0)] = -tau * kr / mu;
        assert!((model.a3 - want_a3).norm() < tol, "A3 = {}", model.a3);
        assert!((model.a4 - want_a4).norm() < tol, "A4 = {}", model.a4);
        assert!((model.a1 - undamped.a1).norm() < tol && (model.a2 - undamped.a2).norm() < tol);
        // E, G and S (hence the block form of S·[G E]) do not depend on ct.
        assert_eq!((model.e, model.g, model.s), (undamped.e, undamped.g, undamped.s));
    }

    #[test]
    fn s_times_g_e_has_the_block_form() {
        let model = QuarterCarModel::new(QuarterCarParams::default());
        let sg = model.s * model.g;
        let se = model.s * model.e;
        // Exact zeros and ones up to round-off of products of O(1e3) magnitudes.
        let tol = 1e-12;
        for i in 0..3 {
            assert!(se.row(i).norm() < tol, "S·E row {i} must be zero: {}", se.row(i));
        }
        for i in 3..6 {
            assert!(sg[i].abs() < tol, "S·G row {i} must be zero: {}", sg[i]);
            for j in 0..3 {
                let want = if i - 3 == j { 1.0 } else { 0.0 };
                assert!((se[(i, j)] - want).abs() < tol, "E22 must be I: {se}");
            }
        }
        // G1 = [0, 0, −1/ms]: the nonlinearity only drives the sprung acceleration.
        let ms = model.params.sprung_mass_kg;
        assert!((model.g1 - Vector3::new(0.0, 0.0, -1.0 / ms)).norm() < tol);
    }

    #[test]
    fn transformed_blocks_have_the_structure_of_notes() {
        let p = QuarterCarParams::default();
        let model = QuarterCarModel::new(p);
        let tol = 1e-9; // round-off of S·A·S⁻¹ with entries up to kr/mu ≈ 5e3
                        // A3: ż4 = −zu (+ ζ), nothing else; A4 = 0.
        let want_a3 = Matrix3::new(-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!((model.a3 - want_a3).norm() < tol, "A3 = {}", model.a3);
        assert!(model.a4.norm() < tol, "A4 = {}", model.a4);
        // A1, A2 as derived in closed form in the module docs.
        let (ms, mu, ks, bs, kr) = (
            p.sprung_mass_kg,
            p.unsprung_mass_kg,
            p.spring_stiffness_n_per_m,
            p.damping_n_s_per_m,
            p.tire_stiffness_n_per_m,
        );
        let m = ms + mu;
        let want_a1 =
            Matrix3::new(0.0, 0.0, -ms / mu, 0.0, 0.0, 1.0, ks / ms, -ks / ms, -bs * m / (ms * mu));
        let want_a2 = Matrix3::new(kr / mu, 0.0, 0.0, 0.0, 0.0, 0.0, bs * kr / (ms * mu), 0.0, 0.0);
        assert!((model.a1 - want_a1).norm() < tol, "A1 = {}", model.a1);
        assert!((model.a2 - want_a2).norm() < tol, "A2 = {}", model.a2);
        // C̄ = [[C1, 0], [C21, C2]] with C1 selecting zs and żs, C2 invertible.
        let want_c1 = Matrix2x3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!((model.c1 - want_c1).norm() < 1e-12);
        let ct = model.c * model.s_inv;
        assert!(ct.fixed_view::<2, 3>(0, 3).norm() < 1e-12, "y1 must not depend on z2");
        assert!(model.c2.determinant().abs() > 1e-9, "C2 must be invertible");
        // S does not use the unmeasured zu in the z2 rows, so z2 = T·y is exact.
        assert!(model.s.fixed_view::<3, 1>(3, 0).norm() == 0.0);
    }

    #[test]
    fn transformed_dynamics_equal_s_times_original() {
        let model = QuarterCarModel::new(QuarterCarParams::default());
        let mut rng = Rng(42);
        for _ in 0..200 {
            let (x, u, f) = random_case(&mut rng);
            let z = model.s * x;
            let lhs = model.transformed_derivative(&z, &u, &f);
            let rhs = model.s * model.derivative(&x, &u, &f);
            for i in 0..6 {
                // Round-off relative to the largest term (kr/mu·zu ≈ 250 m/s² at most).
                assert!(rel_err(lhs[i], rhs[i]) < 1e-10, "row {i}: {} vs {}", lhs[i], rhs[i]);
            }
        }
    }

    #[test]
    fn notes_identities_hold() {
        let p = QuarterCarParams::default();
        let model = QuarterCarModel::new(p);
        let mut rng = Rng(7);
        for _ in 0..100 {
            let (x, u, f) = random_case(&mut rng);
            let dz = model.s * model.derivative(&x, &u, &f);
            // Round-off of sums of terms up to ≈ 1e4 in magnitude, relative.
            assert!(rel_err(dz[3], -x[0] + f.road_m) < 1e-11, "ż4 = −zu + ζ");
            assert!(
                rel_err(dz[4], model.gamma22(u.wheel_torque_n_m) + f.tire_force_n) < 1e-11,
                "ż5 = Γ22 + Fx"
            );
            let want6 =
                u.engine_torque_n_m - u.wheel_torque_n_m / u.gear_ratio + f.engine_friction_n_m;
            assert!(rel_err(dz[5], want6) < 1e-11, "ż6 = Te − Tw/N + f3");
            // żu = (kr·z4 − ms·żs)/mu.
            let z = model.s * x;
            let vu =
                (p.tire_stiffness_n_per_m * z[3] - p.sprung_mass_kg * x[2]) / p.unsprung_mass_kg;
            assert!(rel_err(vu, x[3]) < 1e-12);
            // z2 from the outputs equals the z2 rows of S·x.
            let z2 = model.z2_from_outputs(&model.output(&x));
            for i in 0..3 {
                assert!(rel_err(z2[i], z[3 + i]) < 1e-13);
            }
            // Γ1, Γ2 are the blocks of S·Γ.
            let sgam = model.s * model.gamma(&u);
            let g1 = model.gamma1(&u);
            let g2 = model.gamma2(&u);
            for i in 0..3 {
                assert!(rel_err(sgam[i], g1[i]) < 1e-12);
                assert!(rel_err(sgam[3 + i], g2[i]) < 1e-11);
            }
        }
    }
}
