//! Tuning λ1…λ5 on (the first 0.75 s of) sim1 with a small budget lowers the mean tool
//! error below that of λ = 1, on the data it was tuned on and on the same path with
//! another noise seed.

use flexrobot::sim::{simulate, Scenario, Trajectory};
use flexrobot::Scheme;
use nalgebra::DMatrix;
use tuner::optim::StopReason;
use tuner::tuning::lambda::{tune, Metric, RobotProblem, TuneSettings, TuningData};
use tuner::tuning::{NoiseModel, Parameterisation};

#[test]
fn tuned_lambda_beats_lambda_one() {
    let sc = Scenario::sim1();
    let path = Trajectory::reference_path(sc.ts).unwrap();
    let m = 1500;
    let data = |seed| {
        let ds = simulate(&sc, &path, seed).unwrap();
        TuningData::from_dataset(&ds, DMatrix::identity(8, 8) * 1e-10)
            .unwrap()
            .head(m, 2, 4, 2)
    };
    let noise =
        NoiseModel::robot_default(&sc.nominal, &sc.noise, sc.ts, Parameterisation::Lambda).unwrap();
    let mut p = RobotProblem::robot(
        &sc.nominal,
        Scheme::Euler,
        sc.ts,
        vec![data(1)],
        noise.clone(),
    )
    .unwrap();
    p.metric = Metric::Norm2;
    let mut s = TuneSettings::default();
    s.optimiser.n_samples = 12;
    s.optimiser.n_starts = 1;
    s.optimiser.max_evals = 150;
    let t = tune(&p, None, &s, None, None).unwrap();
    assert!(matches!(
        t.result.stop,
        StopReason::GradientTolerance
            | StopReason::FunctionTolerance
            | StopReason::StepTolerance
            | StopReason::MaxEvaluations
            | StopReason::MaxIterations
    ));
    // deterministic whatever the thread schedule
    let again = tune(&p, None, &s, None, None).unwrap();
    assert_eq!(again.log_params, t.log_params);
    assert_eq!(again.result.evaluations, t.result.evaluations);
    let before = p.evaluate(&[0.0; 5]).unwrap()[0];
    let after = p.evaluate(&t.log_params).unwrap()[0];
    println!(
        "λ = {:?}; mean {} -> {} mm",
        t.params, before.mean, after.mean
    );
    assert!(after.mean < 0.8 * before.mean);
    let other =
        RobotProblem::robot(&sc.nominal, Scheme::Euler, sc.ts, vec![data(2)], noise).unwrap();
    assert!(
        other.evaluate(&t.log_params).unwrap()[0].mean < other.evaluate(&[0.0; 5]).unwrap()[0].mean
    );
}
