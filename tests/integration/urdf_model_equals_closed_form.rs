//! The URDF model (a general serial chain evaluated by the RNEA with dual-number
//! derivatives) equals the closed-form two-axis robot of MODEL.md, and the serial chain
//! is right on a genuinely three-dimensional arm: its exact derivatives match finite
//! differences and it satisfies the invariants of Lagrangian mechanics.

use flexrobot::arm::{ChainJoint, ChainLink, SpecificForceDerivatives};
use flexrobot::sim::Scenario;
use flexrobot::urdf::{chain_from_urdf_str, two_axis_from_urdf};
use flexrobot::{Accelerometer, Arm, JointParams, Robot, Sensors, SerialChain};
use nalgebra::{DMatrix, Matrix3, Matrix3xX, Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N_STATES: usize = 50;
const TOL: f64 = 1e-12;

/// `a == b` entrywise to `tol` relative to the larger magnitude of the two (at least 1).
fn assert_close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    let scale = a.iter().chain(b).fold(1.0_f64, |m, v| m.max(v.abs()));
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * scale,
            "{what}[{k}]: {x} vs {y} (difference {:e}, scale {scale:e})",
            (x - y).abs()
        );
    }
}

fn uniform(rng: &mut ChaCha8Rng, n: usize, half_width: f64) -> Vec<f64> {
    (0..n)
        .map(|_| rng.random_range(-half_width..half_width))
        .collect()
}

#[test]
fn urdf_robot_has_the_nominal_parameters() {
    let urdf = two_axis_from_urdf().unwrap();
    let closed = Robot::two_axis_nominal();
    assert_eq!(
        urdf.joints(),
        &[JointParams::NOMINAL_AXIS1, JointParams::NOMINAL_AXIS2]
    );
    assert_eq!(urdf.sensors(), closed.sensors());
    assert_eq!(urdf.task_axes(), closed.task_axes());
    let Arm::Chain(chain) = urdf.arm() else {
        panic!("the URDF robot must be a serial chain")
    };
    let names: Vec<_> = chain.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["joint1", "joint2"]);
    let masses: Vec<_> = chain.links().iter().map(|l| l.mass).collect();
    assert_eq!(masses, [90.0, 80.0]);
    assert_eq!(chain.gravity(), 9.81);
    assert_eq!(chain.tool_translation(), &Vector3::new(1.40, 0.0, 0.0));
}

#[test]
fn urdf_arm_equals_closed_form_arm() {
    let (urdf, closed) = (two_axis_from_urdf().unwrap(), Robot::two_axis_nominal());
    let (a, b) = (urdf.arm(), closed.arm());
    let (mut da, mut db) = (a.new_data(), b.new_data());
    let mut rng = ChaCha8Rng::seed_from_u64(20240611);
    let offsets = [Vector3::zeros(), Vector3::new(0.01, 0.0, 0.005)];
    for _ in 0..N_STATES {
        let q = uniform(&mut rng, 2, 3.0);
        let qd = uniform(&mut rng, 2, 3.0);
        let qdd = uniform(&mut rng, 2, 20.0);

        let (mut ma, mut mb) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
        a.mass_matrix(&mut da, &q, &mut ma);
        b.mass_matrix(&mut db, &q, &mut mb);
        assert_close("M", ma.as_slice(), mb.as_slice(), TOL);

        let (mut ta, mut tb) = (vec![0.0; 2], vec![0.0; 2]);
        a.inverse_dynamics(&mut da, &q, &qd, &qdd, &mut ta);
        b.inverse_dynamics(&mut db, &q, &qd, &qdd, &mut tb);
        assert_close("τ", &ta, &tb, TOL);

        a.gravity_torque(&mut da, &q, &mut ta);
        b.gravity_torque(&mut db, &q, &mut tb);
        assert_close("G", &ta, &tb, TOL);

        a.coriolis_matrix(&mut da, &q, &qd, &mut ma);
        b.coriolis_matrix(&mut db, &q, &qd, &mut mb);
        assert_close("C", ma.as_slice(), mb.as_slice(), TOL);

        let (mut dqa, mut dqda) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
        let (mut dqb, mut dqdb) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
        a.inverse_dynamics_derivatives(&mut da, &q, &qd, &qdd, &mut dqa, &mut dqda);
        b.inverse_dynamics_derivatives(&mut db, &q, &qd, &qdd, &mut dqb, &mut dqdb);
        assert_close("∂τ/∂q", dqa.as_slice(), dqb.as_slice(), TOL);
        assert_close("∂τ/∂q̇", dqda.as_slice(), dqdb.as_slice(), TOL);

        let (va, vb) = (
            a.potential_energy(&mut da, &q),
            b.potential_energy(&mut db, &q),
        );
        assert_close("V", &[va], &[vb], TOL);

        let ((ra, pa), (rb, pb)) = (a.tool_pose(&mut da, &q), b.tool_pose(&mut db, &q));
        assert_close("R_wt", ra.as_slice(), rb.as_slice(), TOL);
        assert_close("p", pa.as_slice(), pb.as_slice(), TOL);

        for r in &offsets {
            let (mut ja, mut jb) = (Matrix3xX::zeros(2), Matrix3xX::zeros(2));
            a.point_jacobian(&mut da, &q, r, &mut ja);
            b.point_jacobian(&mut db, &q, r, &mut jb);
            assert_close("J_r", ja.as_slice(), jb.as_slice(), TOL);

            let (ba, bb) = (
                a.point_acceleration_bias(&mut da, &q, &qd, r),
                b.point_acceleration_bias(&mut db, &q, &qd, r),
            );
            assert_close("J̇_r q̇", ba.as_slice(), bb.as_slice(), TOL);

            let (fa, parts_a) = force_and_derivatives(a, &mut da, &q, &qd, &qdd, r);
            let (fb, parts_b) = force_and_derivatives(b, &mut db, &q, &qd, &qdd, r);
            assert_close("f_t", fa.as_slice(), fb.as_slice(), TOL);
            for (k, name) in ["∂f/∂q", "∂f/∂q̇", "∂f/∂q̈"].iter().enumerate() {
                assert_close(name, parts_a[k].as_slice(), parts_b[k].as_slice(), TOL);
            }
            // without derivatives the same value, to rounding: the chain takes it from the
            // link-frame outward pass then, from the world-frame pass with them
            let mut f0 = Vector3::zeros();
            a.specific_force(&mut da, &q, &qd, &qdd, r, &mut f0, None);
            assert_close("f_t without derivatives", f0.as_slice(), fa.as_slice(), TOL);
        }
    }
}

/// The specific force f_t at the point `r` of the tool frame and its exact derivatives
/// [∂f/∂q, ∂f/∂q̇, ∂f/∂q̈] (each 3 × n).
fn force_and_derivatives(
    arm: &Arm, d: &mut flexrobot::ArmData, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>,
) -> (Vector3<f64>, [Matrix3xX<f64>; 3]) {
    let n = arm.dof();
    let mut f = Vector3::zeros();
    let mut parts = [
        Matrix3xX::zeros(n),
        Matrix3xX::zeros(n),
        Matrix3xX::zeros(n),
    ];
    let [dq, dqd, dqdd] = &mut parts;
    let derivs = SpecificForceDerivatives { dq, dqd, dqdd };
    arm.specific_force(d, q, qd, qdd, r, &mut f, Some(derivs));
    (f, parts)
}

/// A random flexible-joint state near the static deflection: arm angles, motor angles a
/// few mrad away, speeds.
fn random_state(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let mut x = uniform(rng, 4 * n, 2.0);
    for i in 0..n {
        x[n + i] = x[i] + rng.random_range(-3e-3..3e-3);
    }
    x
}

fn check_robots_agree(urdf: &Robot, closed: &Robot, seed: u64) {
    let (mut da, mut db) = (urdf.new_data(), closed.new_data());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (nx, nz) = (8, 4);
    for _ in 0..N_STATES {
        let x = random_state(&mut rng, 2);
        let u = uniform(&mut rng, 2, 3000.0);
        let w = [
            rng.random_range(-10.0..10.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-20.0..20.0),
            rng.random_range(-20.0..20.0),
        ];
        let (mut fa, mut fb) = (vec![0.0; nx], vec![0.0; nx]);
        urdf.dynamics(&mut da, &x, &u, Some(&w), &mut fa).unwrap();
        closed.dynamics(&mut db, &x, &u, Some(&w), &mut fb).unwrap();
        assert_close("f(x,u,w)", &fa, &fb, TOL);
        urdf.dynamics(&mut da, &x, &u, None, &mut fa).unwrap();
        closed.dynamics(&mut db, &x, &u, None, &mut fb).unwrap();
        assert_close("f(x,u)", &fa, &fb, TOL);

        let (mut fxa, mut fxb) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nx));
        let (mut fwa, mut fwb) = (DMatrix::zeros(nx, 4), DMatrix::zeros(nx, 4));
        urdf.dynamics_jacobians(&mut da, &x, &u, Some(&w), &mut fa, &mut fxa, Some(&mut fwa))
            .unwrap();
        closed
            .dynamics_jacobians(&mut db, &x, &u, Some(&w), &mut fb, &mut fxb, Some(&mut fwb))
            .unwrap();
        assert_close("f", &fa, &fb, TOL);
        assert_close("∂f/∂x", fxa.as_slice(), fxb.as_slice(), TOL);
        assert_close("∂f/∂w", fwa.as_slice(), fwb.as_slice(), TOL);

        let (mut za, mut zb) = (vec![0.0; nz], vec![0.0; nz]);
        urdf.measurement(&mut da, &x, &u, &mut za).unwrap();
        closed.measurement(&mut db, &x, &u, &mut zb).unwrap();
        assert_close("h", &za, &zb, TOL);
        let (mut ha, mut hb) = (DMatrix::zeros(nz, nx), DMatrix::zeros(nz, nx));
        urdf.measurement_jacobian(&mut da, &x, &u, &mut za, &mut ha)
            .unwrap();
        closed
            .measurement_jacobian(&mut db, &x, &u, &mut zb, &mut hb)
            .unwrap();
        assert_close("h (with H)", &za, &zb, TOL);
        assert_close("∂h/∂x", ha.as_slice(), hb.as_slice(), TOL);

        let (mut pa, mut pb) = (vec![0.0; 2], vec![0.0; 2]);
        urdf.tool_position(&mut da, &x[..2], &mut pa).unwrap();
        closed.tool_position(&mut db, &x[..2], &mut pb).unwrap();
        assert_close("p(qa)", &pa, &pb, TOL);
        let (mut ja, mut jb) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
        urdf.tool_jacobian(&mut da, &x[..2], &mut ja).unwrap();
        closed.tool_jacobian(&mut db, &x[..2], &mut jb).unwrap();
        assert_close("J(qa)", ja.as_slice(), jb.as_slice(), TOL);
        urdf.tool_acceleration_bias(&mut da, &x[..2], &x[4..6], &mut pa)
            .unwrap();
        closed
            .tool_acceleration_bias(&mut db, &x[..2], &x[4..6], &mut pb)
            .unwrap();
        assert_close("J̇ q̇", &pa, &pb, TOL);

        let (ea, eb) = (
            urdf.energy(&mut da, &x).unwrap(),
            closed.energy(&mut db, &x).unwrap(),
        );
        assert_close("energy", &[ea], &[eb], TOL);
    }
}

#[test]
fn urdf_robot_equals_closed_form_robot() {
    check_robots_agree(
        &two_axis_from_urdf().unwrap(),
        &Robot::two_axis_nominal(),
        11,
    );
}

#[test]
fn urdf_robot_equals_closed_form_robot_with_mounted_accelerometer() {
    // sim3's accelerometer: 10 mm further along link 2 and 5 mm along its z, rotated 0.5°
    // about y, with a bias
    let sensors = Scenario::sim3_sensors(&Sensors::nominal_planar());
    let urdf = two_axis_from_urdf()
        .unwrap()
        .with_sensors(sensors.clone())
        .unwrap();
    let closed = Robot::two_axis_nominal().with_sensors(sensors).unwrap();
    check_robots_agree(&urdf, &closed, 12);
}

#[test]
fn scaled_link_mass_equals_closed_form_model_error() {
    // the paper's sim2 model error m2 +5 %: scale_link_mass scales mass and inertia
    let urdf = two_axis_from_urdf().unwrap();
    let Arm::Chain(chain) = urdf.arm() else {
        panic!("a chain")
    };
    let heavier = urdf
        .with_arm(Arm::Chain(chain.scale_link_mass(1, 1.05).unwrap()))
        .unwrap();
    let mut p = flexrobot::TwoAxisParams::NOMINAL;
    p.m2 *= 1.05;
    p.i2 *= 1.05;
    let closed = Robot::two_axis(
        p,
        [JointParams::NOMINAL_AXIS1, JointParams::NOMINAL_AXIS2],
        Sensors::nominal_planar(),
    )
    .unwrap();
    check_robots_agree(&heavier, &closed, 13);
}

// ------------------------------------------------------------------ a 3-D serial chain

fn vec3(rng: &mut ChaCha8Rng, half_width: f64) -> Vector3<f64> {
    Vector3::from_column_slice(&uniform(rng, 3, half_width))
}

fn random_rotation(rng: &mut ChaCha8Rng) -> Matrix3<f64> {
    let axis = Unit::new_normalize(vec3(rng, 1.0).add_scalar(1e-3));
    *Rotation3::from_axis_angle(&axis, rng.random_range(-2.0..2.0)).matrix()
}

/// A six-axis arm with tilted, non-parallel axes, general (non-diagonal) inertias and an
/// offset, rotated tool frame.
fn six_axis_chain() -> SerialChain {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let axes = [
        Vector3::z(),
        Vector3::y(),
        Vector3::y(),
        Vector3::new(1.0, 0.2, 0.0),
        Vector3::new(0.1, 1.0, 0.3),
        Vector3::new(0.0, -0.4, 1.0),
    ];
    let mut joints = Vec::new();
    let mut links = Vec::new();
    for (i, a) in axes.iter().enumerate() {
        joints.push(ChainJoint {
            name: format!("j{}", i + 1),
            origin_rotation: random_rotation(&mut rng),
            origin_translation: vec3(&mut rng, 0.5),
            axis: a.normalize(),
        });
        // principal moments satisfying the triangle inequality, rotated generally
        let d = Vector3::new(
            rng.random_range(0.5..2.0),
            rng.random_range(0.5..2.0),
            rng.random_range(0.5..2.0),
        );
        let r = random_rotation(&mut rng);
        let principal = Matrix3::from_diagonal(&Vector3::new(d.y + d.z, d.x + d.z, d.x + d.y));
        links.push(ChainLink {
            name: format!("l{}", i + 1),
            mass: rng.random_range(2.0..30.0),
            com: vec3(&mut rng, 0.3),
            inertia: r * principal * r.transpose(),
        });
    }
    SerialChain::new(
        joints,
        links,
        random_rotation(&mut rng),
        Vector3::new(0.1, -0.05, 0.2),
        9.81,
    )
    .unwrap()
}

struct Probe {
    arm: Arm,
    d: flexrobot::ArmData,
}

impl Probe {
    fn new(chain: SerialChain) -> Self {
        let arm = Arm::Chain(chain);
        let d = arm.new_data();
        Self { arm, d }
    }
    fn n(&self) -> usize {
        self.arm.dof()
    }
    fn tau(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let mut t = vec![0.0; self.n()];
        self.arm.inverse_dynamics(&mut self.d, q, qd, qdd, &mut t);
        t
    }
    fn mass(&mut self, q: &[f64]) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.n(), self.n());
        self.arm.mass_matrix(&mut self.d, q, &mut m);
        m
    }
    fn force(&mut self, q: &[f64], qd: &[f64], qdd: &[f64], r: &Vector3<f64>) -> Vector3<f64> {
        let mut f = Vector3::zeros();
        self.arm
            .specific_force(&mut self.d, q, qd, qdd, r, &mut f, None);
        f
    }
}

/// Central difference of `f` along the unit direction `k` of `x`.
fn central(x: &[f64], k: usize, h: f64, mut f: impl FnMut(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
    xp[k] += h;
    xm[k] -= h;
    let (fp, fm) = (f(&xp), f(&xm));
    fp.iter()
        .zip(&fm)
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect()
}

const FD_H: f64 = 1e-6;
const FD_TOL: f64 = 1e-6;

#[test]
fn chain_derivatives_match_finite_differences() {
    let mut p = Probe::new(six_axis_chain());
    let n = p.n();
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let r = Vector3::new(0.03, 0.02, -0.01);
    for _ in 0..10 {
        let q = uniform(&mut rng, n, 3.0);
        let qd = uniform(&mut rng, n, 2.0);
        let qdd = uniform(&mut rng, n, 5.0);

        let (mut dq, mut dqd) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        p.arm
            .inverse_dynamics_derivatives(&mut p.d, &q, &qd, &qdd, &mut dq, &mut dqd);
        let mut fd = DMatrix::zeros(n, n);
        let mut fdd = DMatrix::zeros(n, n);
        for k in 0..n {
            fd.set_column(k, &central(&q, k, FD_H, |x| p.tau(x, &qd, &qdd)).into());
            fdd.set_column(k, &central(&qd, k, FD_H, |x| p.tau(&q, x, &qdd)).into());
        }
        assert_close("∂τ/∂q vs FD", dq.as_slice(), fd.as_slice(), FD_TOL);
        assert_close("∂τ/∂q̇ vs FD", dqd.as_slice(), fdd.as_slice(), FD_TOL);
        // ∂τ/∂q̈ = M
        for k in 0..n {
            fd.set_column(k, &central(&qdd, k, FD_H, |x| p.tau(&q, &qd, x)).into());
        }
        assert_close("∂τ/∂q̈ = M", p.mass(&q).as_slice(), fd.as_slice(), FD_TOL);

        let (f, parts) = force_and_derivatives(&p.arm, &mut p.d, &q, &qd, &qdd, &r);
        for (which, exact) in parts.iter().enumerate() {
            let mut fd = Matrix3xX::zeros(n);
            for k in 0..n {
                let col = match which {
                    0 => central(&q, k, FD_H, |x| {
                        p.force(x, &qd, &qdd, &r).as_slice().to_vec()
                    }),
                    1 => central(&qd, k, FD_H, |x| {
                        p.force(&q, x, &qdd, &r).as_slice().to_vec()
                    }),
                    _ => central(&qdd, k, FD_H, |x| {
                        p.force(&q, &qd, x, &r).as_slice().to_vec()
                    }),
                };
                fd.set_column(k, &Vector3::from_column_slice(&col));
            }
            let name = ["∂f/∂q vs FD", "∂f/∂q̇ vs FD", "∂f/∂q̈ vs FD"][which];
            assert_close(name, exact.as_slice(), fd.as_slice(), FD_TOL);
        }

        // G = ∂V/∂q
        let mut g = vec![0.0; n];
        p.arm.gravity_torque(&mut p.d, &q, &mut g);
        let gv: Vec<f64> = (0..n)
            .map(|k| central(&q, k, FD_H, |x| vec![p.arm.potential_energy(&mut p.d, x)])[0])
            .collect();
        assert_close("G = ∂V/∂q", &g, &gv, FD_TOL);

        // J_r = ∂p_r/∂q, with p_r = p + R_wt r
        let mut j = Matrix3xX::zeros(n);
        p.arm.point_jacobian(&mut p.d, &q, &r, &mut j);
        let mut jfd = Matrix3xX::zeros(n);
        for k in 0..n {
            let col = central(&q, k, FD_H, |x| {
                let (rot, pos) = p.arm.tool_pose(&mut p.d, x);
                (pos + rot * r).as_slice().to_vec()
            });
            jfd.set_column(k, &Vector3::from_column_slice(&col));
        }
        assert_close("J_r vs FD", j.as_slice(), jfd.as_slice(), FD_TOL);

        // J̇ q̇ = d/dt (J q̇) along q(t) = q + t q̇
        let bias = p.arm.point_acceleration_bias(&mut p.d, &q, &qd, &r);
        let jq = |x: &[f64], p: &mut Probe| {
            let mut j = Matrix3xX::zeros(n);
            p.arm.point_jacobian(&mut p.d, x, &r, &mut j);
            j * nalgebra::DVector::from_column_slice(&qd)
        };
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + FD_H * b).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - FD_H * b).collect();
        let bfd = (jq(&qp, &mut p) - jq(&qm, &mut p)) / (2.0 * FD_H);
        assert_close("J̇ q̇ vs FD", bias.as_slice(), bfd.as_slice(), FD_TOL);

        // f_t = R_wtᵀ (J_r q̈ + J̇_r q̇ − g_w) from the world-frame Jacobian path
        let (rot, _) = p.arm.tool_pose(&mut p.d, &q);
        let acc = &j * nalgebra::DVector::from_column_slice(&qdd);
        let world = Vector3::new(acc[0], acc[1], acc[2]) + bias + Vector3::new(0.0, 0.0, 9.81);
        assert_close(
            "f_t",
            f.as_slice(),
            (rot.transpose() * world).as_slice(),
            1e-12,
        );
    }
}

#[test]
fn chain_obeys_lagrangian_invariants() {
    let mut p = Probe::new(six_axis_chain());
    let n = p.n();
    let mut rng = ChaCha8Rng::seed_from_u64(123);
    for _ in 0..N_STATES {
        let q = uniform(&mut rng, n, 3.0);
        let qd = uniform(&mut rng, n, 2.0);
        let qdd = uniform(&mut rng, n, 5.0);
        let m = p.mass(&q);
        assert_close("M = Mᵀ", m.as_slice(), m.transpose().as_slice(), 1e-14);
        let eig = m.clone().symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0, "M is not positive definite: {eig}");

        let mut c = DMatrix::zeros(n, n);
        p.arm.coriolis_matrix(&mut p.d, &q, &qd, &mut c);
        let mut g = vec![0.0; n];
        p.arm.gravity_torque(&mut p.d, &q, &mut g);
        let rhs = &m * nalgebra::DVector::from_column_slice(&qdd)
            + &c * nalgebra::DVector::from_column_slice(&qd)
            + nalgebra::DVector::from_column_slice(&g);
        assert_close(
            "τ = M q̈ + C q̇ + G",
            &p.tau(&q, &qd, &qdd),
            rhs.as_slice(),
            1e-12,
        );

        // Ṁ − 2C skew, Ṁ by a central difference along q̇
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + FD_H * b).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - FD_H * b).collect();
        let mdot = (p.mass(&qp) - p.mass(&qm)) / (2.0 * FD_H);
        let s = &mdot - 2.0 * &c;
        let st = -s.transpose();
        assert_close("Ṁ − 2C skew", s.as_slice(), st.as_slice(), FD_TOL);
        // and C q̇ is the velocity term of the inverse dynamics
        let zero = vec![0.0; n];
        let velocity: Vec<f64> = p
            .tau(&q, &qd, &zero)
            .iter()
            .zip(&g)
            .map(|(t, g)| t - g)
            .collect();
        let cq = &c * nalgebra::DVector::from_column_slice(&qd);
        assert_close("C q̇", &velocity, cq.as_slice(), 1e-12);
    }
}

#[test]
fn six_axis_robot_jacobians_match_finite_differences() {
    let chain = six_axis_chain();
    let n = chain.dof();
    let joints = vec![JointParams::NOMINAL_AXIS2; n];
    let robot = Robot::new(
        Arm::Chain(chain),
        joints,
        Sensors {
            encoder_noise_std: 1e-6,
            accelerometer: Accelerometer {
                rotation: Accelerometer::rotation_about_y(0.3),
                offset: Vector3::new(0.02, -0.01, 0.03),
                bias: Vector3::new(0.1, 0.2, -0.1),
                axes: vec![0, 1, 2],
                noise_std: 0.05,
            },
            gyro: None,
        },
        vec![0, 1, 2],
    )
    .unwrap();
    let mut d = robot.new_data();
    let (nx, nz) = (4 * n, robot.n_measurement());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..5 {
        let x = random_state(&mut rng, n);
        let u = uniform(&mut rng, n, 500.0);
        let w = uniform(&mut rng, 2 * n, 10.0);
        let mut f = vec![0.0; nx];
        let mut fx = DMatrix::zeros(nx, nx);
        let mut fw = DMatrix::zeros(nx, 2 * n);
        robot
            .dynamics_jacobians(&mut d, &x, &u, Some(&w), &mut f, &mut fx, Some(&mut fw))
            .unwrap();
        let mut fd = DMatrix::zeros(nx, nx);
        for k in 0..nx {
            let col = central(&x, k, 1e-7, |x| {
                let mut f = vec![0.0; nx];
                robot.dynamics(&mut d, x, &u, Some(&w), &mut f).unwrap();
                f
            });
            fd.set_column(k, &col.into());
        }
        assert_close("∂f/∂x vs FD", fx.as_slice(), fd.as_slice(), FD_TOL);

        let mut z = vec![0.0; nz];
        let mut hx = DMatrix::zeros(nz, nx);
        robot
            .measurement_jacobian(&mut d, &x, &u, &mut z, &mut hx)
            .unwrap();
        let mut hd = DMatrix::zeros(nz, nx);
        for k in 0..nx {
            let col = central(&x, k, 1e-7, |x| {
                let mut z = vec![0.0; nz];
                robot.measurement(&mut d, x, &u, &mut z).unwrap();
                z
            });
            hd.set_column(k, &col.into());
        }
        assert_close("∂h/∂x vs FD", hx.as_slice(), hd.as_slice(), FD_TOL);
    }
}

// ------------------------------------------------------------------ URDF conventions

/// A 3-D URDF arm: tilted origins (rpy), an inertial with rpy, and a heavy bracket on a
/// fixed joint (`tests/data/bracket_arm.urdf`).
const BRACKET_ARM: &str = include_str!("../data/bracket_arm.urdf");

#[test]
fn fixed_joints_merge_like_a_locked_revolute_joint() {
    // The bracket on a fixed joint must behave exactly as on a revolute joint held at 0:
    // this checks transform composition and the parallel-axis merge of inertia.
    let revolute = crate::common::edit(
        BRACKET_ARM,
        r#"name="bracket_joint" type="fixed""#,
        r#"name="bracket_joint" type="revolute""#,
    );
    let fixed = chain_from_urdf_str(BRACKET_ARM, "tcp", 9.81).unwrap();
    let locked = chain_from_urdf_str(&revolute, "tcp", 9.81).unwrap();
    assert_eq!((fixed.dof(), locked.dof()), (2, 3));
    let mut a = Probe::new(fixed);
    let mut b = Probe::new(locked);
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let r = Vector3::new(0.01, 0.02, 0.03);
    for _ in 0..N_STATES {
        let q = uniform(&mut rng, 2, 3.0);
        let qd = uniform(&mut rng, 2, 2.0);
        let qdd = uniform(&mut rng, 2, 5.0);
        let ext = |v: &[f64]| vec![v[0], 0.0, v[1]];
        let (q3, qd3, qdd3) = (ext(&q), ext(&qd), ext(&qdd));
        let ta = a.tau(&q, &qd, &qdd);
        let tb = b.tau(&q3, &qd3, &qdd3);
        assert_close("τ", &ta, &[tb[0], tb[2]], TOL);
        let (ma, mb) = (a.mass(&q), b.mass(&q3));
        let sub = [mb[(0, 0)], mb[(2, 0)], mb[(0, 2)], mb[(2, 2)]];
        assert_close("M", ma.as_slice(), &sub, TOL);
        let (fa, fb) = (a.force(&q, &qd, &qdd, &r), b.force(&q3, &qd3, &qdd3, &r));
        assert_close("f_t", fa.as_slice(), fb.as_slice(), TOL);
        let ((ra, pa), (rb, pb)) = (
            a.arm.tool_pose(&mut a.d, &q),
            b.arm.tool_pose(&mut b.d, &q3),
        );
        assert_close("R_wt", ra.as_slice(), rb.as_slice(), TOL);
        assert_close("p", pa.as_slice(), pb.as_slice(), TOL);
        let (va, vb) = (
            a.arm.potential_energy(&mut a.d, &q),
            b.arm.potential_energy(&mut b.d, &q3),
        );
        assert_close("V", &[va], &[vb], TOL);
    }
}

#[test]
fn urdf_origin_rpy_is_rz_ry_rx() {
    let (roll, pitch, yaw) = (0.3, -0.5, 1.1);
    let urdf = format!(
        r#"<robot name="r">
  <link name="base"/>
  <joint name="j" type="revolute">
    <origin xyz="0.1 0.2 0.3" rpy="{roll} {pitch} {yaw}"/>
    <parent link="base"/><child link="body"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 1.5707963267948966"/>
      <mass value="2"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.5"/>
    </inertial>
  </link>
</robot>"#
    );
    let chain = chain_from_urdf_str(&urdf, "body", 9.81).unwrap();
    let expected = Rotation3::from_euler_angles(roll, pitch, yaw);
    let r = chain.joints()[0].origin_rotation;
    assert_close("R_o", r.as_slice(), expected.matrix().as_slice(), 1e-15);
    // an inertial turned 90° about z swaps ixx and iyy
    let i = chain.links()[0].inertia;
    let swapped = Matrix3::from_diagonal(&Vector3::new(0.3, 0.1, 0.5));
    assert_close("I", i.as_slice(), swapped.as_slice(), 1e-15);
}
