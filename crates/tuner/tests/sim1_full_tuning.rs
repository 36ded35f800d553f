//! The measurement of the report: λ1…λ5 on the full sim1 reference path (EKF Euler,
//! additive Q) with the default budget. Slow: `cargo test --release -p tuner --test
//! sim1_full_tuning -- --ignored --nocapture`.

use flexrobot::sim::{simulate, Scenario, Trajectory};
use flexrobot::Scheme;
use nalgebra::DMatrix;
use std::time::Instant;
use tuner::optim::Progress;
use tuner::tuning::lambda::{tune, Metric, RobotProblem, TuneSettings, TuningData};
use tuner::tuning::{NoiseModel, Parameterisation};

#[test]
#[ignore]
fn tune_lambda_on_full_sim1() {
    let sc = Scenario::sim1();
    let ds = simulate(&sc, &Trajectory::reference_path(sc.ts).unwrap(), 1).unwrap();
    println!("samples: {}", ds.len());
    let noise =
        NoiseModel::robot_default(&sc.nominal, &sc.noise, sc.ts, Parameterisation::Lambda).unwrap();
    println!(
        "Q̃ diag {:?}\nR̃ diag {:?}",
        noise.q_tilde().diagonal().as_slice(),
        noise.r_tilde().diagonal().as_slice()
    );
    let data = TuningData::from_dataset(&ds, DMatrix::identity(8, 8) * 1e-10).unwrap();
    let mut p = RobotProblem::robot(&sc.nominal, Scheme::Euler, sc.ts, vec![data], noise).unwrap();
    p.metric = Metric::Norm2;
    let t0 = Instant::now();
    let before = p.evaluate(&[0.0; 5]).unwrap()[0];
    println!(
        "one evaluation: {:.3} s; λ = 1: mean {:.5} mm, max {:.5} mm",
        t0.elapsed().as_secs_f64(),
        before.mean,
        before.max
    );
    let prog = |p: &Progress| {
        eprintln!(
            "  {:?}: {} evaluations, best {:.6}",
            p.phase, p.evaluations, p.best
        )
    };
    let t0 = Instant::now();
    let t = tune(&p, None, &TuneSettings::default(), Some(&prog), None).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let after = p.evaluate(&t.log_params).unwrap()[0];
    println!(
        "wall {wall:.2} s, {} evaluations, stop {:?}",
        t.result.evaluations, t.result.stop
    );
    println!("λ = {:?}", t.params);
    println!("objective {:.6} -> {:.6}", t.initial_objective, t.objective);
    println!(
        "mean {:.5} -> {:.5} mm, max {:.5} -> {:.5} mm",
        before.mean, after.mean, before.max, after.max
    );
    for m in &t.result.minima {
        println!(
            "  minimum f = {:.6} at λ = {:?} ({:?}, {} hits)",
            m.f,
            m.x.iter().map(|v| v.exp()).collect::<Vec<_>>(),
            m.stop,
            m.hits
        );
    }
    assert!(after.mean < before.mean);
}
