//! The prediction-error method recovers physical parameters of the robot that made a
//! log, from the log alone (motor torques, encoders, accelerometer; no tool truth): a
//! true two-axis robot whose gear stiffnesses k1 are 10 % and viscous frictions fv 20 %
//! above the nominal model, simulated along the reference path (RK4 at Ts/10, MODEL.md's
//! noise), and identified from the nominal robot. The estimates must lie within the
//! issue's tolerances (k1 2 %, fv 10 %) and within three of their own standard errors of
//! the truth; the log-likelihood must rise. Parameter names are checked, and setting one
//! parameter sets that one only.

use flexrobot::sim::{simulate, NoiseLevels, Scenario, Trajectory};
use flexrobot::Robot;
use tuner::identify::{identify, IdentifyLog, IdentifySettings, PhysicalParameter};

fn true_robot(nominal: &Robot) -> Robot {
    let joints = nominal
        .joints()
        .iter()
        .map(|j| flexrobot::params::JointParams {
            k1: j.k1 * 1.10,
            viscous_friction: j.viscous_friction * 1.20,
            ..*j
        })
        .collect();
    nominal.with_joints(joints).unwrap()
}

fn log(samples: usize, seed: u64) -> (Robot, Robot, IdentifyLog) {
    let nominal = Robot::two_axis_nominal();
    let truth = true_robot(&nominal);
    let sc = Scenario::new(
        "k1 + 10 %, fv + 20 %",
        "",
        nominal.clone(),
        truth.clone(),
        NoiseLevels::MODEL,
    )
    .unwrap();
    let ds = simulate(&sc, &Trajectory::reference_path(sc.ts).unwrap(), seed).unwrap();
    let (nu, nz) = (nominal.n_input(), nominal.n_measurement());
    let log = IdentifyLog {
        u: ds.u.data[..samples * nu].to_vec(),
        z: ds.z.data[..samples * nz].to_vec(),
    };
    (nominal, truth, log)
}

#[test]
fn stiffness_and_friction_are_recovered_within_their_standard_errors() {
    let (nominal, truth, log) = log(2500, 3);
    let params = PhysicalParameter::parse_all(&nominal, &["k1", "fv"]).unwrap();
    assert_eq!(params.len(), 4);
    let r = identify(
        &nominal,
        &[log],
        &params,
        &IdentifySettings::default(),
        None,
        None,
    )
    .unwrap();
    println!(
        "{:?} after {} evaluations; runs (stop, iterations, -l/M) {:?}",
        r.optimisation.stop,
        r.optimisation.evaluations,
        r.optimisation
            .runs
            .iter()
            .map(|l| (l.stop, l.iterations, l.f))
            .collect::<Vec<_>>()
    );
    assert!(
        r.log_likelihood > r.initial_log_likelihood,
        "ℓ {} -> {}",
        r.initial_log_likelihood,
        r.log_likelihood
    );
    for (i, p) in params.iter().enumerate() {
        let (est, sd, want) = (r.estimate[i], r.std_error[i], p.value(&truth).unwrap());
        let rel = (est - want).abs() / want;
        println!(
            "{p}: nominal {:.4e}, true {want:.4e}, identified {est:.4e} ± {sd:.2e} ({:.2} %, {:.2} σ)",
            r.nominal[i],
            100.0 * rel,
            (est - want).abs() / sd
        );
        let tol = if p.to_string().starts_with("k1") {
            0.02
        } else {
            0.10
        };
        assert!(
            rel < tol,
            "{p}: {est:.4e} is {:.2} % from {want:.4e}",
            100.0 * rel
        );
        assert!(sd.is_finite() && sd > 0.0, "{p}: standard error {sd}");
        assert!(
            (est - want).abs() <= 3.0 * sd,
            "{p}: {est:.4e} is {:.1} standard errors ({sd:.2e}) from {want:.4e}",
            (est - want).abs() / sd
        );
    }
    assert!(r.not_identifiable.is_empty(), "{:?}", r.not_identifiable);
    // a slow log at Ts = 0.5 ms: twice RK4's sub-steps would move no estimate by a tenth
    // of its standard error
    assert_eq!(r.discretisation_shift.len(), 4);
    assert!(
        r.discretisation_biased.is_empty() && r.discretisation_shift.iter().all(|s| s.abs() < 0.1),
        "{:?}",
        r.discretisation_shift
    );
    // the identified robot carries the estimates
    assert_eq!(params[0].value(&r.robot).unwrap(), r.estimate[0]);
}

#[test]
fn parameter_names_are_checked() {
    let nominal = Robot::two_axis_nominal();
    for bad in ["k9", "k1[2]", "k1[x]", "fv["] {
        let e = PhysicalParameter::parse_all(&nominal, &[bad]).unwrap_err();
        assert!(
            e.to_string().contains(bad.split('[').next().unwrap()),
            "{bad}: {e}"
        );
    }
    let e = PhysicalParameter::parse_all(&nominal, &["k1", "k1[0]"]).unwrap_err();
    assert!(e.to_string().contains("twice"), "{e}");
    let ps = PhysicalParameter::parse_all(&nominal, &["mass[1]", "acc_bias"]).unwrap();
    assert_eq!(ps.len(), 4);
    // setting a parameter sets that parameter only
    let heavier = ps[0].apply(&nominal, 30.0).unwrap();
    assert_eq!(ps[0].value(&heavier).unwrap(), 30.0);
    assert_eq!(
        ps[1].value(&heavier).unwrap(),
        ps[1].value(&nominal).unwrap()
    );
    // a sensor rotation is set through its rotation vector, and reads back
    let rot =
        PhysicalParameter::parse_all(&nominal, &["acc_rotation[1]", "acc_offset[2]"]).unwrap();
    let tilted = rot[0].apply(&nominal, 0.01).unwrap();
    assert!((rot[0].value(&tilted).unwrap() - 0.01).abs() < 1e-12);
    let r = tilted.sensors().accelerometer.rotation;
    assert!(
        (r[(0, 2)] - 0.01f64.sin()).abs() < 1e-15,
        "a rotation about y: {r}"
    );
    let moved = rot[1].apply(&tilted, -0.004).unwrap();
    assert_eq!(moved.sensors().accelerometer.offset[2], -0.004);
    assert!((rot[0].value(&moved).unwrap() - 0.01).abs() < 1e-12);
    // a gyro quantity needs a gyro, a planar link's centre of mass lies on the link
    for bad in ["gyro_bias", "gyro_rotation[1]"] {
        let e = PhysicalParameter::parse_all(&nominal, &[bad]).unwrap_err();
        assert!(e.to_string().contains("no gyro"), "{bad}: {e}");
    }
    let e = PhysicalParameter::parse_all(&nominal, &["com_y"]).unwrap_err();
    assert!(e.to_string().contains("com_x only"), "{e}");
    // the planar arm's centre along the link, in metres, reads back (MODEL.md: c2 l2)
    let com = PhysicalParameter::parse_all(&nominal, &["com_x[1]"]).unwrap();
    let further = com[0].apply(&nominal, 0.6).unwrap();
    assert!((com[0].value(&further).unwrap() - 0.6).abs() < 1e-12);
    let flexrobot::Arm::TwoAxis(a) = further.arm() else {
        panic!("two-axis")
    };
    assert!((a.params().c2 * a.params().l2 - 0.6).abs() < 1e-12);
    // the six-axis spindle's centre of mass and the gyro's mounting read back
    let six = Robot::six_axis();
    let ps = PhysicalParameter::parse_all(&six, &["com_z[5]", "gyro_rotation[0]", "gyro_bias[2]"])
        .unwrap();
    for (p, v) in ps.iter().zip([0.09, 0.01, 2e-3]) {
        let changed = p.apply(&six, v).unwrap();
        assert!((p.value(&changed).unwrap() - v).abs() < 1e-12, "{p}");
        for q in ps.iter().filter(|q| *q != p) {
            assert_eq!(
                q.value(&changed).unwrap(),
                q.value(&six).unwrap(),
                "{p} moved {q}"
            );
        }
    }
    // a link's moments of inertia: each diagonal entry alone, the rest of the tensor, the
    // mass and the centre kept; the planar arm's is its i1/i2 about y, and only that
    let ps =
        PhysicalParameter::parse_all(&six, &["inertia_xx[5]", "inertia_zz[5]", "mass[5]"]).unwrap();
    let flexrobot::Arm::Chain(c) = six.arm() else {
        panic!("a chain")
    };
    let before = c.links()[5].clone();
    let more_inertia = ps[0].apply(&six, 0.3).unwrap();
    let flexrobot::Arm::Chain(c) = more_inertia.arm() else {
        panic!("a chain")
    };
    let after = &c.links()[5];
    assert_eq!(ps[0].value(&more_inertia).unwrap(), 0.3);
    assert_eq!(after.inertia[(0, 0)], 0.3);
    assert_eq!((after.mass, after.com), (before.mass, before.com));
    for (i, j) in [(1, 1), (2, 2), (0, 1), (0, 2), (1, 2)] {
        assert_eq!(after.inertia[(i, j)], before.inertia[(i, j)], "({i}, {j})");
    }
    assert_eq!(
        ps[1].value(&more_inertia).unwrap(),
        ps[1].value(&six).unwrap()
    );
    assert!(
        ps[0].apply(&six, -1.0).is_err(),
        "a negative moment of inertia"
    );
    let planar = PhysicalParameter::parse_all(&nominal, &["inertia_yy[1]"]).unwrap();
    let turned = planar[0].apply(&nominal, 2.5).unwrap();
    let flexrobot::Arm::TwoAxis(a) = turned.arm() else {
        panic!("two-axis")
    };
    assert_eq!(
        (a.params().i2, planar[0].value(&turned).unwrap()),
        (2.5, 2.5)
    );
    let e = PhysicalParameter::parse_all(&nominal, &["inertia_xx"]).unwrap_err();
    assert!(e.to_string().contains("inertia_yy only"), "{e}");
}
