//! Tuning λ1…λ5 on (the first 0.75 s of) sim1 with a small budget lowers the mean tool
//! error below that of λ = 1, on the data it was tuned on and on the same path with
//! another noise seed.

use flexrobot::sim::Scenario;
use flexrobot::Scheme;
use tuner::optim::StopReason;
use tuner::tuning::lambda::{tune, Metric, RobotProblem, TuneSettings};
use tuner::tuning::Parameterisation;

#[test]
fn tuned_lambda_beats_lambda_one() {
    let sc = Scenario::sim1();
    let m = 1500;
    let mut p =
        RobotProblem::scenario(&sc, 1, Some(m), Scheme::Euler, Parameterisation::Lambda).unwrap();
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
        RobotProblem::scenario(&sc, 2, Some(m), Scheme::Euler, Parameterisation::Lambda).unwrap();
    assert!(
        other.evaluate(&t.log_params).unwrap()[0].mean < other.evaluate(&[0.0; 5]).unwrap()[0].mean
    );
}
