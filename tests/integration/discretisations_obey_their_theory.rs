//! The discretisations of the flexible-joint robot against mathematics, not against
//! themselves: exact Jacobians against central differences of the discrete map,
//! convergence orders 1 (Euler) and 4 (RK4), stability by the stability functions
//! $R(z)$ of the schemes, energy conservation without friction and its decay with it,
//! and the process noise of the paper's (4.2).
//!
//! The state mixes angles (~1 rad), gear deflections (~1e-3 rad) and rates (~0.5 rad/s);
//! Jacobians are compared in the dimensionless coordinates $\tilde x = S^{-1}x$ with
//! $S = \mathrm{diag}(1, 1, 1, 1, T_s^{-1}, \dots)$ (angles in rad, rates in rad per
//! sample), where every block of $\partial F/\partial x$ is of order one.

use crate::common::joints_edited;
use approx::assert_relative_eq;
use flexrobot::study::{default_variants, discretisation_study, reference_pose};
use flexrobot::{DiscreteRobot, Discretization, Error, Robot, Scheme};
use nalgebra::{Complex, DMatrix};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const NX: usize = 8;
const NW: usize = 4;

fn discrete(robot: &Robot, scheme: Scheme, ts: f64, n: usize) -> DiscreteRobot {
    DiscreteRobot::new(robot.clone(), Discretization::new(scheme, ts, n).unwrap()).unwrap()
}

/// A random state near a static equilibrium: pose within ±0.4 rad of the reference
/// pose, the equilibrium deflection plus up to ±2e-4 rad, rigid velocities up to
/// ±0.5 rad/s and deflection rates up to ±0.05 rad/s; the holding torque; a torque
/// disturbance of the paper's size (σ_a = 2, σ_m = 5 Nm).
fn random_state(robot: &Robot, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let r0 = reference_pose();
    let qa = [
        r0[0] + rng.random_range(-0.4..0.4),
        r0[1] + rng.random_range(-0.4..0.4),
    ];
    let mut d = robot.new_data();
    let (mut x, mut u) = (vec![0.0; NX], vec![0.0; 2]);
    robot
        .static_equilibrium(&mut d, &qa, &mut x, &mut u)
        .unwrap();
    for i in 0..2 {
        x[2 + i] += rng.random_range(-2e-4..2e-4);
        let v = rng.random_range(-0.5..0.5);
        let e = rng.random_range(-0.05..0.05);
        x[4 + i] = v + 0.5 * e;
        x[6 + i] = v - 0.5 * e;
    }
    let w = vec![
        2.0 * rng.random_range(-1.0..1.0),
        2.0 * rng.random_range(-1.0..1.0),
        5.0 * rng.random_range(-1.0..1.0),
        5.0 * rng.random_range(-1.0..1.0),
    ];
    (x, u, w)
}

/// $S^{-1}$ applied to the rows and $S$ to the columns of a state-to-state matrix.
fn scaled(m: &DMatrix<f64>, ts: f64) -> DMatrix<f64> {
    let s = |i: usize| if i < 4 { 1.0 } else { 1.0 / ts };
    DMatrix::from_fn(m.nrows(), m.ncols(), |r, c| {
        m[(r, c)] / s(r) * if m.ncols() == NX { s(c) } else { 1.0 }
    })
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0_f64, |a, v| a.max(v.abs()))
}

/// Richardson-extrapolated central differences of `step`,
/// $D = \tfrac13\big(4C(\varepsilon/2) - C(\varepsilon)\big)$ with $C$ the central
/// difference (error $O(\varepsilon^4)$), with respect to x (ε = 1e-5 rad for angles,
/// 1e-4 rad/s for rates: small against the tanh(αq̇m) scale 1/α = 1e-2 rad/s) and
/// w (ε = 1 Nm; F is nearly linear in w).
fn fd_jacobians(
    model: &DiscreteRobot, x: &[f64], u: &[f64], w: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut d = model.new_data();
    let mut f = |x: &[f64], w: &[f64]| {
        let mut out = vec![0.0; NX];
        model.step(&mut d, x, u, Some(w), &mut out).unwrap();
        out
    };
    let mut central = |wrt_x: bool, c: usize, eps: f64| -> Vec<f64> {
        let base = if wrt_x { x } else { w };
        let (mut p, mut m) = (base.to_vec(), base.to_vec());
        p[c] += eps;
        m[c] -= eps;
        let (a, b) = if wrt_x {
            (f(&p, w), f(&m, w))
        } else {
            (f(x, &p), f(x, &m))
        };
        a.iter()
            .zip(&b)
            .map(|(a, b)| (a - b) / (2.0 * eps))
            .collect()
    };
    let mut richardson = |wrt_x: bool, c: usize, eps: f64| -> Vec<f64> {
        let coarse = central(wrt_x, c, eps);
        let fine = central(wrt_x, c, eps / 2.0);
        fine.iter()
            .zip(&coarse)
            .map(|(f, c)| (4.0 * f - c) / 3.0)
            .collect()
    };
    let mut fx = DMatrix::zeros(NX, NX);
    for c in 0..NX {
        let col = richardson(true, c, if c < 4 { 1e-5 } else { 1e-4 });
        fx.column_mut(c).copy_from_slice(&col);
    }
    let mut fw = DMatrix::zeros(NX, NW);
    for c in 0..NW {
        let col = richardson(false, c, 1.0);
        fw.column_mut(c).copy_from_slice(&col);
    }
    (fx, fw)
}

#[test]
fn discrete_jacobians_equal_central_differences_of_the_step() {
    let robot = Robot::two_axis_nominal();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for ts in [0.5e-3, 2e-3] {
        for scheme in [Scheme::Euler, Scheme::Rk4] {
            for n in [1, 3] {
                let model = discrete(&robot, scheme, ts, n);
                let mut d = model.new_data();
                for _ in 0..5 {
                    let (x, u, w) = random_state(&robot, &mut rng);
                    let mut x_next = vec![0.0; NX];
                    let mut fx = DMatrix::zeros(NX, NX);
                    let mut fw = DMatrix::zeros(NX, NW);
                    model
                        .step_jacobians(
                            &mut d,
                            &x,
                            &u,
                            Some(&w),
                            &mut x_next,
                            &mut fx,
                            Some(&mut fw),
                        )
                        .unwrap();
                    // the Jacobian pass takes the same step
                    let mut x_plain = vec![0.0; NX];
                    model.step(&mut d, &x, &u, Some(&w), &mut x_plain).unwrap();
                    assert_eq!(x_next, x_plain);

                    let (fx_fd, fw_fd) = fd_jacobians(&model, &x, &u, &w);
                    let (a, a_fd) = (scaled(&fx, ts), scaled(&fx_fd, ts));
                    let err = max_abs(&(&a - &a_fd)) / max_abs(&a);
                    assert!(
                        err < 1e-6,
                        "{scheme:?}×{n} Ts={ts}: ∂F/∂x off by {err:e} (rel)"
                    );
                    let (b, b_fd) = (scaled(&fw, ts), scaled(&fw_fd, ts));
                    let err = max_abs(&(&b - &b_fd)) / max_abs(&b);
                    assert!(
                        err < 1e-6,
                        "{scheme:?}×{n} Ts={ts}: ∂F/∂w off by {err:e} (rel)"
                    );
                    // and entry by entry where an entry is not negligible in its block
                    for (m, m_fd) in [(&a, &a_fd), (&b, &b_fd)] {
                        let big = 1e-3 * max_abs(m);
                        for (v, v_fd) in m.iter().zip(m_fd.iter()) {
                            if v.abs() > big {
                                assert_relative_eq!(*v, *v_fd, max_relative = 1e-5);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// One-sample errors ‖F(x) − F*(x)‖ (raw, SI) at `states`, F* = RK4 with h = 1 µs.
fn one_sample_errors(
    robot: &Robot, scheme: Scheme, ts: f64, n: usize, states: &[(Vec<f64>, Vec<f64>)],
    reference: &[Vec<f64>],
) -> Vec<f64> {
    let model = discrete(robot, scheme, ts, n);
    let mut d = model.new_data();
    states
        .iter()
        .zip(reference)
        .map(|((x, u), xr)| {
            let mut x1 = vec![0.0; NX];
            model.step(&mut d, x, u, None, &mut x1).unwrap();
            x1.iter()
                .zip(xr)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// Halving h at fixed Ts divides the one-sample (global over Ts) error by 2^p.
///
/// The asymptotic range is narrow for RK4: the fastest time scales are the 24 Hz mode
/// (ω ≈ 150 rad/s) and the Coulomb smoothing, tanh(αq̇m) with α q̈m ~ 200 1/s; at
/// h = 1 ms the next term still shifts some states' ratios to ~24, and below h ≈ 100 µs
/// the errors (~1e-13) meet the rounding of the reference (~1e-14). So: Euler at
/// Ts = 1 ms with n = 4…32 (h = 250…31 µs, measured ratios 1.96–2.03), RK4 at
/// Ts = 1 ms with n = 2, 4, 8 (h = 500…125 µs, measured ratios 15.4–17.6).
/// Reference: RK4 with h = 1 µs. Error: Euclidean norm of the raw state error.
#[test]
fn euler_is_first_order_and_rk4_fourth_order() {
    let robot = Robot::two_axis_nominal();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let states: Vec<_> = (0..8)
        .map(|_| {
            let (x, u, _) = random_state(&robot, &mut rng);
            (x, u)
        })
        .collect();
    for (scheme, ts, ns, range) in [
        (Scheme::Euler, 1e-3, &[4, 8, 16, 32][..], 1.7..2.3),
        (Scheme::Rk4, 1e-3, &[2, 4, 8][..], 12.0..20.0),
    ] {
        let fine = discrete(&robot, Scheme::Rk4, ts, (ts / 1e-6).round() as usize);
        let mut d = fine.new_data();
        let reference: Vec<Vec<f64>> = states
            .iter()
            .map(|(x, u)| {
                let mut x1 = vec![0.0; NX];
                fine.step(&mut d, x, u, None, &mut x1).unwrap();
                x1
            })
            .collect();
        let errors: Vec<Vec<f64>> = ns
            .iter()
            .map(|&n| one_sample_errors(&robot, scheme, ts, n, &states, &reference))
            .collect();
        for k in 1..ns.len() {
            for (j, (coarse, finer)) in errors[k - 1].iter().zip(&errors[k]).enumerate() {
                let ratio = coarse / finer;
                assert!(
                    range.contains(&ratio),
                    "{scheme:?} Ts={ts} n={}→{}, state {j}: error {coarse:e} → {finer:e}, ratio {ratio}",
                    ns[k - 1],
                    ns[k]
                );
            }
        }
    }
}

/// Continuous eigenvalues of ∂f/∂x at the static equilibrium of the reference pose.
fn continuous_eigenvalues(robot: &Robot) -> (Vec<Complex<f64>>, Vec<f64>, Vec<f64>) {
    let mut d = robot.new_data();
    let (mut x, mut u) = (vec![0.0; NX], vec![0.0; 2]);
    robot
        .static_equilibrium(&mut d, &reference_pose(), &mut x, &mut u)
        .unwrap();
    let mut xdot = vec![0.0; NX];
    let mut a = DMatrix::zeros(NX, NX);
    robot
        .dynamics_jacobians(&mut d, &x, &u, None, &mut xdot, &mut a, None)
        .unwrap();
    assert!(xdot.iter().all(|v| v.abs() < 1e-9), "not at rest: {xdot:?}");
    (a.complex_eigenvalues().iter().copied().collect(), x, u)
}

/// The scheme's stability function R(z) applied n times: the exact eigenvalues of
/// ∂F/∂x at an equilibrium, where every stage sees the same A.
fn amplification(scheme: Scheme, z: Complex<f64>, n: usize) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    let r = match scheme {
        Scheme::Euler => one + z,
        Scheme::Rk4 => one + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0,
    };
    r.powu(n as u32)
}

fn discrete_eigenvalues(robot: &Robot, scheme: Scheme, ts: f64, n: usize) -> Vec<Complex<f64>> {
    let (_, x, u) = continuous_eigenvalues(robot);
    let model = discrete(robot, scheme, ts, n);
    let mut d = model.new_data();
    let mut x1 = vec![0.0; NX];
    let mut fx = DMatrix::zeros(NX, NX);
    model
        .step_jacobians(&mut d, &x, &u, None, &mut x1, &mut fx, None)
        .unwrap();
    fx.complex_eigenvalues().iter().copied().collect()
}

fn spectral_radius(ev: &[Complex<f64>]) -> f64 {
    ev.iter().map(|l| l.norm()).fold(0.0, f64::max)
}

#[test]
fn eigenvalues_of_the_discrete_jacobian_are_the_stability_function_of_the_continuous_ones() {
    let robot = Robot::two_axis_nominal();
    let (lambda, _, _) = continuous_eigenvalues(&robot);
    for ts in [0.5e-3, 1e-3, 2e-3] {
        for (scheme, n) in default_variants() {
            let mut mu = discrete_eigenvalues(&robot, scheme, ts, n);
            // match each R(hλ)^n to its nearest discrete eigenvalue, without replacement
            for l in &lambda {
                let want = amplification(scheme, l * (ts / n as f64), n);
                let (k, dist) = mu
                    .iter()
                    .enumerate()
                    .map(|(k, m)| (k, (m - want).norm()))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                assert!(
                    dist < 1e-7,
                    "{scheme:?}×{n} Ts={ts}: R(hλ)^n = {want} for λ = {l}, nearest {}",
                    mu[k]
                );
                mu.swap_remove(k);
            }
        }
    }
}

fn growing(ev: &[Complex<f64>]) -> usize {
    ev.iter().filter(|l| l.norm() > 1.0 + 1e-9).count()
}

/// MODEL.md: "forward Euler is unstable at Ts = 1 ms". True of the flexible modes, but
/// the open-loop robot held by a constant torque is itself unstable at the reference
/// pose (gravity tips link 1: a real eigenvalue ≈ +0.31 1/s), so *every* discrete map,
/// the exact one included, has spectral radius > 1. What tells the schemes apart is
/// whether they make a damped mode grow: more eigenvalues outside the unit circle than
/// the exact flow e^{ATs} has (one).
#[test]
fn euler_makes_the_flexible_modes_grow_at_1_ms_and_rk4_does_not() {
    let robot = Robot::two_axis_nominal();
    let (lambda, _, _) = continuous_eigenvalues(&robot);
    let unstable: Vec<_> = lambda.iter().filter(|l| l.re > 0.0).collect();
    assert_eq!(unstable.len(), 1, "one growing continuous mode: {lambda:?}");
    let drift = *unstable[0];
    assert!(
        drift.im == 0.0 && (0.2..0.5).contains(&drift.re),
        "the gravitational drift {drift}"
    );

    let ts = 1e-3;
    let exact = (drift.re * ts).exp();
    let euler = discrete_eigenvalues(&robot, Scheme::Euler, ts, 1);
    let rk4 = discrete_eigenvalues(&robot, Scheme::Rk4, ts, 1);
    assert!(
        spectral_radius(&euler) > 1.0 + 1e-3,
        "Euler×1 ρ = {}",
        spectral_radius(&euler)
    );
    assert_eq!(
        growing(&euler),
        3,
        "Euler×1: drift and a flexible pair grow: {euler:?}"
    );
    assert!(spectral_radius(&rk4) > 1.0, "RK4×1 also > 1 (the drift)");
    assert!(
        spectral_radius(&rk4) <= exact + 1e-9,
        "RK4×1 ρ = {}, exact {exact}",
        spectral_radius(&rk4)
    );
    assert_eq!(growing(&rk4), 1, "RK4×1: only the drift grows: {rk4:?}");

    // Euler keeps a damped mode iff |1 + hλ| ≤ 1 ⇔ h ≤ −2 Re λ / |λ|² = 2ζ/ω. The
    // fastest flexible mode sets the limit (≈ 0.79 ms; at 0.5 ms Euler is stable, with
    // |1 + hλ| ≈ 0.9984 per sample against the exact 0.9956: a third of the damping).
    let h_max = lambda
        .iter()
        .filter(|l| l.re < 0.0)
        .map(|l| -2.0 * l.re / l.norm_sqr())
        .fold(f64::INFINITY, f64::min);
    assert!((0.5e-3..1e-3).contains(&h_max), "Euler's limit {h_max}");
    for (h, grows) in [(0.97 * h_max, 1), (1.03 * h_max, 3), (0.5e-3, 1)] {
        let mu = discrete_eigenvalues(&robot, Scheme::Euler, h, 1);
        assert_eq!(growing(&mu), grows, "Euler×1 at h = {h}: {mu:?}");
    }
    // and the study reports the same
    let rows = discretisation_study(
        &robot,
        &[0.5e-3, 1e-3],
        &[(Scheme::Euler, 1), (Scheme::Rk4, 1)],
        1,
    )
    .unwrap();
    let stable: Vec<bool> = rows.iter().map(|r| r.stable).collect();
    assert_eq!(stable, [true, true, false, true]);
    assert_relative_eq!(
        rows[2].spectral_radius,
        spectral_radius(&euler),
        max_relative = 1e-12
    );
    assert_relative_eq!(rows[2].exact_spectral_radius, exact, max_relative = 1e-12);
}

/// Dissipation of the joints set to zero.
fn conservative(robot: &Robot) -> Robot {
    joints_edited(robot, |j| {
        j.damping = 0.0;
        j.viscous_friction = 0.0;
        j.coulomb_friction = 0.0;
    })
}

/// From the static equilibrium of the reference pose with the holding torque removed
/// (u = 0) and a deflection rate that rings the gears, integrate 1 s in samples of
/// 1 ms of RK4 × 100 (h = 10 µs) and return the energy at every sample, and the
/// kinetic energy at the end.
fn energies(robot: &Robot) -> (Vec<f64>, f64) {
    let mut d = robot.new_data();
    let (mut x, mut u) = (vec![0.0; NX], vec![0.0; 2]);
    robot
        .static_equilibrium(&mut d, &reference_pose(), &mut x, &mut u)
        .unwrap();
    x[4] = 0.03;
    x[7] = -0.02;
    let u = [0.0, 0.0];
    let model = discrete(robot, Scheme::Rk4, 1e-3, 100);
    let mut dd = model.new_data();
    let mut e = vec![robot.energy(&mut d, &x).unwrap()];
    let mut x1 = vec![0.0; NX];
    for _ in 0..1000 {
        model.step(&mut dd, &x, &u, None, &mut x1).unwrap();
        x.copy_from_slice(&x1);
        e.push(robot.energy(&mut d, &x).unwrap());
    }
    let mut at_rest = x.clone();
    at_rest[4..].fill(0.0);
    let kinetic = e[e.len() - 1] - robot.energy(&mut d, &at_rest).unwrap();
    (e, kinetic)
}

/// Energy scale of the arm in its gravity field, m_total g (l1 + l2) ≈ 4.2 kJ: the
/// energy zero (gravity at the shoulder) is arbitrary, so relative means to this.
const ENERGY_SCALE: f64 = 170.0 * 9.81 * 2.5;

#[test]
fn without_dissipation_fine_rk4_conserves_energy() {
    let (e, kinetic) = energies(&conservative(&Robot::two_axis_nominal()));
    let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max);
    // gravity does real work meanwhile: the unheld arm falls
    assert!(kinetic > 100.0, "kinetic energy after 1 s: {kinetic} J");
    assert!(
        drift <= 1e-8 * ENERGY_SCALE,
        "energy drift {drift:e} J of {}",
        e[0]
    );
}

#[test]
fn with_dissipation_energy_never_increases() {
    let nominal = Robot::two_axis_nominal();
    let damping_only = joints_edited(&nominal, |j| {
        j.viscous_friction = 0.0;
        j.coulomb_friction = 0.0;
    });
    for robot in [nominal, damping_only] {
        let (e, _) = energies(&robot);
        for (k, pair) in e.windows(2).enumerate() {
            assert!(
                pair[1] <= pair[0] + 1e-10 * ENERGY_SCALE,
                "energy rose at sample {k}: {} → {} J",
                pair[0],
                pair[1]
            );
        }
        assert!(
            e[0] - e[e.len() - 1] > 1e-3,
            "nothing was dissipated: {} → {}",
            e[0],
            e[e.len() - 1]
        );
    }
}

/// Q from `process_noise` is symmetric, PSD of rank dim w, and equals B Qv Bᵀ with B
/// the finite-difference derivative of `step` with respect to w, for a diagonal Qv of
/// the paper's sizes (σa = 2, σm = 5 Nm) and a random full one.
fn check_process_noise(variants: &[(Scheme, usize)]) {
    let robot = Robot::two_axis_nominal();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let diag = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![4.0, 4.0, 25.0, 25.0]));
    let l = DMatrix::from_fn(NW, NW, |r, c| {
        if c <= r {
            rng.random_range(-3.0..3.0)
        } else {
            0.0
        }
    });
    let full = &l * l.transpose() + DMatrix::identity(NW, NW);
    for &(scheme, n) in variants {
        let ts = 0.5e-3;
        let model = discrete(&robot, scheme, ts, n);
        let mut d = model.new_data();
        for qv in [&diag, &full] {
            for _ in 0..3 {
                let (x, u, _) = random_state(&robot, &mut rng);
                let mut q = DMatrix::zeros(NX, NX);
                model.process_noise(&mut d, &x, &u, qv, &mut q).unwrap();
                assert_eq!(q, q.transpose(), "Q symmetric");
                let (_, b_fd) = fd_jacobians(&model, &x, &u, &[0.0; NW]);
                let q_fd = &b_fd * qv * b_fd.transpose();
                // S⁻¹ Q S⁻ᵀ: rates per sample
                let sc = |m: &DMatrix<f64>| {
                    DMatrix::from_fn(NX, NX, |r, c| {
                        let s = |i: usize| if i < 4 { 1.0 } else { ts };
                        m[(r, c)] * s(r) * s(c)
                    })
                };
                let (qs, qs_fd) = (sc(&q), sc(&q_fd));
                let err = max_abs(&(&qs - &qs_fd)) / max_abs(&qs);
                assert!(
                    err < 1e-6,
                    "{scheme:?}×{n}: Q off B_fd Qv B_fdᵀ by {err:e} (rel)"
                );
                // Euler: Γ = h ∂f/∂w has no angle rows (w enters the accelerations only)
                let zero_angles = scheme == Scheme::Euler && n == 1;
                for i in 0..NX {
                    if zero_angles && i < 4 {
                        assert_eq!(q[(i, i)], 0.0);
                    } else {
                        assert!(q[(i, i)] > 0.0);
                        assert_relative_eq!(q[(i, i)], q_fd[(i, i)], max_relative = 1e-6);
                    }
                }
                // PSD of rank ≤ 4 (= dim w): in scaled coordinates, where it is well posed
                let eig = qs.symmetric_eigen().eigenvalues;
                let top = eig.max();
                assert!(eig.iter().all(|&v| v >= -1e-12 * top), "Q not PSD: {eig}");
                let positive = eig.iter().filter(|&&v| v > 1e-9 * top).count();
                assert_eq!(positive, NW, "rank of Q: {eig}");
            }
        }
    }
}

#[test]
fn process_noise_is_b_qv_bt_with_one_substep() {
    check_process_noise(&[(Scheme::Euler, 1), (Scheme::Rk4, 1)]);
}

/// Sub-steps chain Γ through every step; `process_noise` must do so too.
#[test]
fn process_noise_is_b_qv_bt_with_substeps() {
    check_process_noise(&[(Scheme::Euler, 3), (Scheme::Rk4, 3)]);
}

#[test]
fn study_rejects_empty_and_impossible_settings() {
    let robot = Robot::two_axis_nominal();
    let v = default_variants();
    let bad = |r: flexrobot::Result<Vec<_>>, what: &str| match r {
        Err(Error::InvalidSetting { name, .. }) => assert_eq!(name, what),
        other => panic!("expected InvalidSetting {what}, got {other:?}"),
    };
    bad(discretisation_study(&robot, &[], &v, 0), "ts");
    bad(discretisation_study(&robot, &[1e-3], &[], 0), "variants");
    bad(discretisation_study(&robot, &[1e-3, 0.0], &v, 0), "ts");
    bad(discretisation_study(&robot, &[-1e-3], &v, 0), "ts");
    bad(discretisation_study(&robot, &[f64::NAN], &v, 0), "ts");
    bad(
        discretisation_study(&robot, &[1e-3], &[(Scheme::Rk4, 0)], 0),
        "substeps",
    );
}

#[test]
fn study_is_reproducible_and_reference_pose_reaches_the_first_corner() {
    let robot = Robot::two_axis_nominal();
    let mut d = robot.new_data();
    let mut p = [0.0; 2];
    robot
        .tool_position(&mut d, &reference_pose(), &mut p)
        .unwrap();
    assert_relative_eq!(p[0], 1.20, epsilon = 1e-12);
    assert_relative_eq!(p[1], 1.05, epsilon = 1e-12);
    assert!(reference_pose()[1].abs() < std::f64::consts::FRAC_PI_2);

    let ts = [0.5e-3, 2e-3];
    let a = discretisation_study(&robot, &ts, &default_variants(), 9).unwrap();
    assert_eq!(
        a,
        discretisation_study(&robot, &ts, &default_variants(), 9).unwrap()
    );
    assert_eq!(a.len(), 12);
    for r in &a {
        assert!(r.tool_error > 0.0 && r.tool_error.is_finite());
        let per_step = match r.scheme {
            Scheme::Euler => 1,
            Scheme::Rk4 => 4,
        };
        assert_eq!(r.evaluations, per_step * r.substeps);
    }
    // more work per sample buys accuracy within each scheme
    for t in a.chunks(6) {
        assert!(t[0].tool_error > t[1].tool_error && t[1].tool_error > t[2].tool_error);
        assert!(t[3].tool_error > t[4].tool_error && t[4].tool_error > t[5].tool_error);
        assert!(t[2].tool_error > t[3].tool_error, "RK4×1 beats Euler×10");
    }
}
