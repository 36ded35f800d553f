//! On a linear time-invariant system with known diagonal $Q_w$ and $R$ the time-varying
//! ALS — an EKF with 10× wrong covariances, linearised along its own trajectory —
//! recovers them, and agrees with the stationary ALS ([`als_diagonal`] with the
//! steady-state gain of the same wrong guess), which is the same estimator once the
//! EKF's gain has settled.
//!
//! Standard errors are measured, not assumed: `REPS` independent logs of `M` samples
//! give the spread $s_i$ of each estimate. The mean over the logs must lie within 3
//! standard errors $s_i/\sqrt{\mathrm{REPS}}$ of the truth, a 5× longer log within
//! $3 s_i/\sqrt 5$ (the error of a least-squares fit of sample moments falls as
//! $1/\sqrt M$), and the stationary ALS on the same data within $s_i$ of the
//! time-varying one: both fit the same sample products, weighted a little differently
//! (per lag vs per sample, rows scaled by $1/\sigma$), so they differ by much less than
//! either differs from the truth.

use crate::common::simulate_diagonal;
use ekf::linear::{LinearMeasurement, LinearSystem};
use ekf::Gaussian;
use nalgebra::{dmatrix, DMatrix, DVector};
use tuner::tuning::als::{
    als_diagonal, als_time_varying, steady_state_gain, AlsSettings, AlsSystem,
    AlsTimeVaryingSettings,
};

const REPS: usize = 10;
const M: usize = 20_000;

struct Case {
    a: DMatrix<f64>,
    c: DMatrix<f64>,
    q: [f64; 2],
    r: [f64; 2],
    qv0: DMatrix<f64>,
    r0: DMatrix<f64>,
}

impl Case {
    fn new() -> Self {
        Self {
            a: dmatrix![0.9, 0.2; 0.0, 0.7],
            c: dmatrix![1.0, 0.0; 0.5, 1.0],
            q: [0.5, 0.2],
            r: [0.1, 0.3],
            // the guess: × 10 in the filter, and unequal σ so that the row scaling matters
            qv0: DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 0.5])),
            r0: DMatrix::from_diagonal(&DVector::from_vec(vec![0.2, 0.5])),
        }
    }

    /// `m` samples of the system with G = I.
    fn simulate(&self, m: usize, seed: u64) -> Vec<f64> {
        let g = DMatrix::identity(2, 2);
        simulate_diagonal(&self.a, &self.c, &g, &self.q, &self.r, m, seed)
    }

    fn truth(&self) -> [f64; 4] {
        [self.q[0], self.q[1], self.r[0], self.r[1]]
    }

    /// (time-varying, stationary) estimates of (Q₁₁, Q₂₂, R₁₁, R₂₂) from one log.
    fn estimate(&self, y: &[f64]) -> ([f64; 4], [f64; 4]) {
        let (n, p) = (2, 2);
        let g = DMatrix::identity(n, n);
        let sys = LinearSystem::new(self.a.clone(), DMatrix::zeros(n, 0), g.clone()).unwrap();
        let meas = LinearMeasurement::new(self.c.clone(), DMatrix::zeros(p, 0)).unwrap();
        let prior = Gaussian::new(&[0.0, 0.0], DMatrix::identity(n, n)).unwrap();
        let s = AlsTimeVaryingSettings::default();
        let tv = als_time_varying(&sys, &meas, &[], y, &prior, &self.qv0, &self.r0, &s).unwrap();
        let l = steady_state_gain(
            &self.a,
            &self.c,
            &(&g * &self.qv0 * g.transpose() * s.guess),
            &(&self.r0 * s.guess),
        )
        .unwrap();
        let st = als_diagonal(
            &AlsSystem::new(self.a.clone(), self.c.clone(), g, l).unwrap(),
            y,
            &AlsSettings {
                lags: s.lags,
                burn_in: s.burn_in,
                ..Default::default()
            },
        )
        .unwrap();
        (
            [tv.qv[(0, 0)], tv.qv[(1, 1)], tv.r[(0, 0)], tv.r[(1, 1)]],
            [st.q[(0, 0)], st.q[(1, 1)], st.r[(0, 0)], st.r[(1, 1)]],
        )
    }
}

#[test]
fn known_covariances_are_recovered_within_standard_errors() {
    let case = Case::new();
    let truth = case.truth();
    let names = ["Q11", "Q22", "R11", "R22"];
    let runs: Vec<_> = (0..REPS)
        .map(|i| case.estimate(&case.simulate(M, 100 + i as u64)))
        .collect();
    let mut sd = [0.0; 4];
    for i in 0..4 {
        let xs: Vec<f64> = runs.iter().map(|(tv, _)| tv[i]).collect();
        let mean = xs.iter().sum::<f64>() / REPS as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (REPS - 1) as f64;
        sd[i] = var.sqrt();
        let se = sd[i] / (REPS as f64).sqrt();
        let max_diff = runs
            .iter()
            .map(|(tv, st)| (tv[i] - st[i]).abs())
            .fold(0.0, f64::max);
        println!(
            "{}: true {:.4}, mean of {REPS} logs {mean:.4} ({:+.2} standard errors), \
             spread s = {:.4}; |time-varying − stationary| ≤ {max_diff:.5} = {:.2} s",
            names[i],
            truth[i],
            (mean - truth[i]) / se,
            sd[i],
            max_diff / sd[i]
        );
        assert!(
            (mean - truth[i]).abs() <= 3.0 * se,
            "{}: mean {mean}",
            names[i]
        );
        // the test has power: the spread is well below the value
        assert!(sd[i] < 0.2 * truth[i], "{}: spread {}", names[i], sd[i]);
        assert!(
            max_diff <= sd[i],
            "{}: stationary differs by {max_diff}",
            names[i]
        );
    }
    // a 5× longer log: the error shrinks as 1/√M
    let long = 5 * M;
    let (tv, st) = case.estimate(&case.simulate(long, 7));
    for i in 0..4 {
        let se = sd[i] / 5f64.sqrt();
        println!(
            "{} from {long} samples: time-varying {:.4}, stationary {:.4}, true {:.4} \
             ({:+.2} standard errors)",
            names[i],
            tv[i],
            st[i],
            truth[i],
            (tv[i] - truth[i]) / se
        );
        assert!(
            (tv[i] - truth[i]).abs() <= 3.0 * se,
            "{}: {}",
            names[i],
            tv[i]
        );
        assert!(
            (tv[i] - st[i]).abs() <= se,
            "{}: stationary {}",
            names[i],
            st[i]
        );
    }
}
