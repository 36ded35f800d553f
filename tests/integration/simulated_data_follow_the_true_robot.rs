//! The simulated data sets: measurements are the true robot's h(x, u) plus noise of the
//! stated σ and bias, the truth follows its own discrete model with the recorded
//! disturbances, the scenarios differ by exactly MODEL.md's percentages, seeds repeat.

use flexrobot::sim::{simulate, NoiseLevels, Scenario, Trajectory};
use flexrobot::{Arm, DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::{DMatrix, Vector3};

fn reference(sc: &Scenario) -> Trajectory {
    Trajectory::reference_path(sc.ts).unwrap()
}

#[test]
fn noise_free_measurements_equal_the_true_measurement_model() {
    for sc in [Scenario::sim1(), Scenario::sim3(), Scenario::sim2()] {
        let name = sc.name.clone();
        let sc = sc.noise_free();
        let ds = simulate(&sc, &reference(&sc), 1).unwrap();
        let mut d = sc.truth.new_data();
        let mut h = vec![0.0; 4];
        for k in 0..ds.len() {
            sc.truth
                .measurement(&mut d, ds.x_true.row(k), ds.u.row(k), &mut h)
                .unwrap();
            assert_eq!(ds.z.row(k), &h[..], "{name} sample {k}");
            assert_eq!(ds.a_true.row(k), &h[2..], "{name} sample {k}");
            assert_eq!(ds.w.row(k), &[0.0; 4], "{name} sample {k}");
        }
    }
}

#[test]
fn the_truth_is_its_discrete_model_driven_by_u_and_w() {
    let sc = Scenario::sim2();
    let ds = simulate(&sc, &reference(&sc), 5).unwrap();
    let model = DiscreteRobot::new(
        sc.truth.clone(),
        Discretization::new(Scheme::Rk4, sc.ts, 10).unwrap(),
    )
    .unwrap();
    let mut d = model.new_data();
    let mut x_next = vec![0.0; 8];
    for k in (0..ds.len() - 1).step_by(97) {
        model
            .step(
                &mut d,
                ds.x_true.row(k),
                ds.u.row(k),
                Some(ds.w.row(k)),
                &mut x_next,
            )
            .unwrap();
        assert_eq!(&x_next[..], ds.x_true.row(k + 1), "sample {k}");
    }
    // the truth starts at rest at its own static equilibrium at the first reference pose
    let x0 = ds.x_true.row(0);
    assert!(x0[4..].iter().all(|&v| v == 0.0));
}

/// Mean and standard deviation of column `c` of `r` (rows of `cols`).
fn stats(r: &[f64], cols: usize, c: usize) -> (f64, f64) {
    let m = r.len() / cols;
    let mean = (0..m).map(|k| r[k * cols + c]).sum::<f64>() / m as f64;
    let var = (0..m)
        .map(|k| (r[k * cols + c] - mean).powi(2))
        .sum::<f64>()
        / (m - 1) as f64;
    (mean, var.sqrt())
}

#[test]
fn noise_statistics_match_sigma_and_bias() {
    let sc = Scenario::sim3();
    let ds = simulate(&sc, &reference(&sc), 11).unwrap();
    let m = ds.len() as f64;
    // h of the true robot without its bias: the residual's mean is the bias
    let mut sensors = sc.truth.sensors().clone();
    let bias = sensors.accelerometer.bias;
    sensors.accelerometer.bias = Vector3::zeros();
    let unbiased = sc.truth.with_sensors(sensors).unwrap();
    let mut d = unbiased.new_data();
    let mut h = vec![0.0; 4];
    let mut r = Vec::with_capacity(4 * ds.len());
    for k in 0..ds.len() {
        unbiased
            .measurement(&mut d, ds.x_true.row(k), ds.u.row(k), &mut h)
            .unwrap();
        r.extend(ds.z.row(k).iter().zip(&h).map(|(z, h)| z - h));
    }
    let n = NoiseLevels::MODEL;
    let expected = [
        (0.0, n.encoder),
        (0.0, n.encoder),
        (bias[0], n.accelerometer),
        (bias[2], n.accelerometer),
    ];
    for (c, &(mu, sigma)) in expected.iter().enumerate() {
        let (mean, std) = stats(&r, 4, c);
        // 5 standard errors: σ/√M for the mean, σ/√(2M) for the standard deviation
        assert!(
            (mean - mu).abs() < 5.0 * sigma / m.sqrt(),
            "channel {c}: mean {mean}, expected {mu}"
        );
        assert!(
            (std - sigma).abs() < 5.0 * sigma / (2.0 * m).sqrt(),
            "channel {c}: σ {std}, expected {sigma}"
        );
    }
    for (c, sigma) in (0..4).map(|i| (i, n.disturbance_sigma(2, i))) {
        let (mean, std) = stats(&ds.w.data, 4, c);
        assert!(mean.abs() < 5.0 * sigma / m.sqrt(), "w{c}: mean {mean}");
        assert!(
            (std - sigma).abs() < 5.0 * sigma / (2.0 * m).sqrt(),
            "w{c}: σ {std}, expected {sigma}"
        );
    }
}

#[test]
fn seeded_runs_repeat_and_seeds_differ() {
    let sc = Scenario::sim2();
    let tr = reference(&sc);
    let a = simulate(&sc, &tr, 42).unwrap();
    let b = simulate(&sc, &tr, 42).unwrap();
    let c = simulate(&sc, &tr, 43).unwrap();
    assert_eq!(a, b);
    assert_ne!(a.z, c.z);
    assert_ne!(a.x_true, c.x_true);
    assert_ne!(a.u, c.u);
    assert!(a.description.contains("sim2") && a.description.contains("seed 42"));
}

fn rel(a: f64, b: f64, f: f64) -> bool {
    (a - b * f).abs() <= 1e-14 * (b * f).abs()
}

#[test]
fn sim2_differs_by_exactly_the_listed_percentages() {
    let sc = Scenario::sim2();
    let (nom, tru) = (&sc.nominal, &sc.truth);
    assert_eq!(nom, &Robot::two_axis_nominal());
    for (n, t) in nom.joints().iter().zip(tru.joints()) {
        assert!(rel(t.k1, n.k1, 1.10) && rel(t.k3, n.k3, 1.10));
        assert!(rel(t.damping, n.damping, 0.70));
        assert!(rel(t.viscous_friction, n.viscous_friction, 1.20));
        assert!(rel(t.coulomb_friction, n.coulomb_friction, 0.80));
        assert!(rel(t.motor_inertia, n.motor_inertia, 1.05));
        assert_eq!(t.gear_ratio, n.gear_ratio);
        assert_eq!(t.coulomb_smoothing, n.coulomb_smoothing);
    }
    let (Arm::TwoAxis(an), Arm::TwoAxis(at)) = (nom.arm(), tru.arm()) else {
        panic!("two-axis arms expected");
    };
    let (pn, pt) = (an.params(), at.params());
    assert!(rel(pt.m2, pn.m2, 1.05) && rel(pt.i2, pn.i2, 1.05));
    assert_eq!(
        (pt.l1, pt.l2, pt.m1, pt.c1, pt.c2, pt.i1, pt.g),
        (pn.l1, pn.l2, pn.m1, pn.c1, pn.c2, pn.i1, pn.g)
    );
    assert_eq!(tru.sensors(), Scenario::sim3().truth.sensors());
    // sim3: only the accelerometer differs
    let s3 = Scenario::sim3();
    assert_eq!(s3.truth.joints(), s3.nominal.joints());
    assert_eq!(s3.truth.arm(), s3.nominal.arm());
    let acc = &s3.truth.sensors().accelerometer;
    assert_eq!(acc.offset, Vector3::new(0.010, 0.0, 0.005));
    assert_eq!(acc.bias, Vector3::new(0.08, 0.0, -0.05));
    let angle = acc.rotation[(0, 2)].atan2(acc.rotation[(0, 0)]);
    assert!((angle - 0.5f64.to_radians()).abs() < 1e-15, "{angle}");
    // sim1: nothing
    let s1 = Scenario::sim1();
    assert_eq!(s1.truth, s1.nominal);
}

#[test]
fn sim2_of_the_urdf_chain_is_the_same_true_robot() {
    // m2 +5 % scales I2 too, as SerialChain::scale_link_mass does
    let closed = Scenario::sim2().truth;
    let chain = Scenario::sim2_of(flexrobot::urdf::two_axis_from_urdf().unwrap())
        .unwrap()
        .truth;
    let (mut dc, mut dh) = (closed.arm().new_data(), chain.arm().new_data());
    let (mut mc, mut mh) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
    for q in [[0.0, 0.0], [0.3, -0.2], [-1.0, 1.3]] {
        closed.arm().mass_matrix(&mut dc, &q, &mut mc);
        chain.arm().mass_matrix(&mut dh, &q, &mut mh);
        assert!(
            (&mc - &mh).norm() < 1e-9 * mc.norm(),
            "q {q:?}: {mc} vs {mh}"
        );
    }
    assert_eq!(closed.joints(), chain.joints());
}

#[test]
fn mismatched_scenarios_and_sample_times_are_rejected() {
    let sc = Scenario::sim1();
    let tr = Trajectory::reference_path(1e-3).unwrap();
    let e = simulate(&sc, &tr, 0).unwrap_err();
    assert!(e.to_string().contains("sampled at 0.001"), "{e}");
    let bad = NoiseLevels {
        encoder: -1.0,
        ..NoiseLevels::MODEL
    };
    let e = Scenario::new("x", "", sc.nominal.clone(), sc.truth.clone(), bad).unwrap_err();
    assert!(e.to_string().contains("encoder"), "{e}");
    assert!(Scenario::by_name("sim4").is_err());
    assert_eq!(Scenario::by_name("SIM2").unwrap(), Scenario::sim2());
}
