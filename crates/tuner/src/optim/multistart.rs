//! Multi-start: a seeded derivative-free global phase (Latin-hypercube or uniform
//! random samples of the box, plus the caller's starting points), then the SQP from the
//! best `n_starts` well-separated samples, in parallel. All local minima found are
//! reported, the best first.

use super::sqp::{run, Curvature, LocalResult, SqpSettings};
use super::{Bounds, Context, Phase, ProgressFn, StopReason};
use crate::error::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;

/// How the global phase samples the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// A Latin hypercube: each coordinate's range cut into `n_samples` strata, one
    /// sample per stratum, strata shuffled independently per coordinate.
    LatinHypercube,
    /// Independent uniform samples.
    Uniform,
}

/// Settings of [`minimize`] (defaults in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultiStartSettings {
    /// Samples of the global phase \[32\].
    pub n_samples: usize,
    /// Local runs \[4\].
    pub n_starts: usize,
    /// Seed of the sampling \[0\].
    pub seed: u64,
    /// Sampling design [`Sampling::LatinHypercube`].
    pub sampling: Sampling,
    /// Total evaluation budget (global phase and all local runs) \[4000\]; each local run
    /// gets an equal share of what the global phase leaves (and at most `local.max_evals`).
    pub max_evals: usize,
    /// Starts closer than this (scaled $\infty$-norm, see [`Bounds::scaled_distance`])
    /// to a better start are skipped [0.1].
    pub start_separation: f64,
    /// Local minima closer than this (scaled) are the same minimum [1e-3].
    pub distinct_tol: f64,
    /// The local SQP.
    pub local: SqpSettings,
}

impl Default for MultiStartSettings {
    fn default() -> Self {
        Self {
            n_samples: 32,
            n_starts: 4,
            seed: 0,
            sampling: Sampling::LatinHypercube,
            max_evals: 4000,
            start_separation: 0.1,
            distinct_tol: 1e-3,
            local: SqpSettings::default(),
        }
    }
}

impl MultiStartSettings {
    /// Check the settings.
    pub fn validate(&self) -> Result<()> {
        self.local.validate()?;
        if self.n_starts == 0 {
            return Err(Error::InvalidSetting {
                name: "n_starts",
                reason: "must be > 0".into(),
            });
        }
        if self.max_evals <= self.n_samples {
            return Err(Error::InvalidSetting {
                name: "max_evals",
                reason: format!(
                    "the budget {} must be more than n_samples = {}: the global search \
                     spends n_samples evaluations before the local runs get any",
                    self.max_evals, self.n_samples
                ),
            });
        }
        for (name, v) in [
            ("start_separation", self.start_separation),
            ("distinct_tol", self.distinct_tol),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidSetting {
                    name,
                    reason: format!("must be finite and >= 0, is {v}"),
                });
            }
        }
        Ok(())
    }
}

/// A local minimum found by one (or more) local runs.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalMinimum {
    /// Where.
    pub x: Vec<f64>,
    /// $f(x)$.
    pub f: f64,
    /// Index of the local run that found it (the first if several did).
    pub start: usize,
    /// How many local runs ended here.
    pub hits: usize,
    /// Why that run stopped.
    pub stop: StopReason,
}

/// The outcome of [`minimize`].
#[derive(Clone, Debug, PartialEq)]
pub struct OptimResult {
    /// The best point.
    pub x: Vec<f64>,
    /// $f(x)$.
    pub f: f64,
    /// Why the run that found `x` stopped (or [`StopReason::Cancelled`] if the flag was set).
    pub stop: StopReason,
    /// All objective evaluations.
    pub evaluations: usize,
    /// The distinct local minima, best first.
    pub minima: Vec<LocalMinimum>,
    /// Each local run, in start order.
    pub runs: Vec<LocalResult>,
    /// The starting points of the local runs.
    pub starts: Vec<Vec<f64>>,
    /// The best value after the global phase and after each iteration of the best run.
    pub history: Vec<f64>,
}

/// Minimise `f` over `bounds`: global sampling (plus `initial` points), then the SQP from
/// the best `n_starts`. Deterministic for a seed.
pub fn minimize<F: Fn(&[f64]) -> f64 + Sync + ?Sized>(
    f: &F, bounds: &Bounds, initial: &[Vec<f64>], settings: &MultiStartSettings,
    progress: Option<ProgressFn<'_>>, cancel: Option<&AtomicBool>,
) -> Result<OptimResult> {
    minimize_with(f, None, bounds, initial, settings, progress, cancel)
}

/// [`minimize`] whose local runs step by `curvature` when given (a bounded Gauss–Newton
/// method, [`Curvature`]).
pub fn minimize_with<F: Fn(&[f64]) -> f64 + Sync + ?Sized>(
    f: &F, curvature: Option<&Curvature<'_>>, bounds: &Bounds, initial: &[Vec<f64>],
    settings: &MultiStartSettings, progress: Option<ProgressFn<'_>>, cancel: Option<&AtomicBool>,
) -> Result<OptimResult> {
    settings.validate()?;
    for (k, x) in initial.iter().enumerate() {
        bounds.check_point(&format!("initial[{k}]"), x)?;
    }
    let ctx = Context::new(f, cancel, progress);
    let mut points: Vec<Vec<f64>> = initial
        .iter()
        .map(|x| {
            let mut x = x.clone();
            bounds.project(&mut x);
            x
        })
        .collect();
    points.extend(sample(
        bounds,
        settings.n_samples,
        settings.sampling,
        settings.seed,
    ));
    if points.is_empty() {
        return Err(Error::EmptyData {
            what: "starting points (no initial points and n_samples = 0)",
        });
    }
    let sampled: Vec<Option<f64>> = points.par_iter().map(|x| ctx.eval(x)).collect();
    if sampled.iter().any(Option::is_none) {
        // cancelled during the global phase: the best sample evaluated so far
        let (mut x, mut f) = (points[0].clone(), f64::INFINITY);
        for (p, v) in points.iter().zip(&sampled) {
            if let Some(v) = *v {
                if v < f {
                    (x, f) = (p.clone(), v);
                }
            }
        }
        return Ok(OptimResult {
            x,
            f,
            stop: StopReason::Cancelled,
            evaluations: sampled.iter().flatten().count(),
            minima: vec![],
            runs: vec![],
            starts: vec![],
            history: vec![f],
        });
    }
    let values: Vec<f64> = sampled.into_iter().flatten().collect();
    ctx.report(Phase::Global);
    // the best samples, ties by index, at least `start_separation` apart
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
    let mut starts: Vec<usize> = Vec::new();
    for &i in &order {
        if starts.len() == settings.n_starts || !values[i].is_finite() {
            break;
        }
        if starts
            .iter()
            .all(|&j| bounds.scaled_distance(&points[i], &points[j]) >= settings.start_separation)
        {
            starts.push(i);
        }
    }
    if starts.is_empty() {
        return Ok(OptimResult {
            x: points[order[0]].clone(),
            f: values[order[0]],
            stop: StopReason::NoFiniteValue,
            evaluations: points.len(),
            minima: vec![],
            runs: vec![],
            starts: vec![],
            history: vec![values[order[0]]],
        });
    }
    let share = (settings.max_evals - points.len()) / starts.len();
    let mut local = settings.local;
    local.max_evals = local.max_evals.min(share).max(1);
    let runs: Vec<LocalResult> = starts
        .par_iter()
        .enumerate()
        .map(|(k, &i)| {
            run(
                &ctx,
                bounds,
                &points[i],
                &local,
                k,
                Some(values[i]),
                curvature,
            )
        })
        .collect();
    let best_run = (0..runs.len())
        .min_by(|&a, &b| runs[a].f.total_cmp(&runs[b].f).then(a.cmp(&b)))
        .expect("at least one start");
    // distinct minima, best first
    let mut by_f: Vec<usize> = (0..runs.len()).collect();
    by_f.sort_by(|&a, &b| runs[a].f.total_cmp(&runs[b].f).then(a.cmp(&b)));
    let mut minima: Vec<LocalMinimum> = Vec::new();
    for k in by_f {
        let r = &runs[k];
        if let Some(m) = minima
            .iter_mut()
            .find(|m| bounds.scaled_distance(&m.x, &r.x) <= settings.distinct_tol)
        {
            m.hits += 1;
            continue;
        }
        minima.push(LocalMinimum {
            x: r.x.clone(),
            f: r.f,
            start: k,
            hits: 1,
            stop: r.stop,
        });
    }
    let stop = if runs.iter().any(|r| r.stop == StopReason::Cancelled) {
        StopReason::Cancelled
    } else {
        runs[best_run].stop
    };
    let mut history = vec![values[order[0]]];
    let mut best = values[order[0]];
    for &v in &runs[best_run].history {
        best = best.min(v);
        history.push(best);
    }
    Ok(OptimResult {
        x: runs[best_run].x.clone(),
        f: runs[best_run].f,
        stop,
        evaluations: points.len() + runs.iter().map(|r| r.evaluations).sum::<usize>(),
        minima,
        runs,
        starts: starts.iter().map(|&i| points[i].clone()).collect(),
        history,
    })
}

/// `n` seeded samples of the box (fixed coordinates at their value).
pub fn sample(bounds: &Bounds, n: usize, how: Sampling, seed: u64) -> Vec<Vec<f64>> {
    let d = bounds.dim();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts = vec![vec![0.0; d]; n];
    for i in 0..d {
        let (lo, hi) = (bounds.lo[i], bounds.hi[i]);
        match how {
            Sampling::Uniform => {
                for p in pts.iter_mut() {
                    p[i] = lo + (hi - lo) * rng.random::<f64>();
                }
            }
            Sampling::LatinHypercube => {
                let mut strata: Vec<usize> = (0..n).collect();
                // Fisher–Yates, explicit so the stream is fixed by the seed alone
                for k in (1..n).rev() {
                    let j = rng.random_range(0..=k);
                    strata.swap(k, j);
                }
                for (p, &s) in pts.iter_mut().zip(&strata) {
                    let u = (s as f64 + rng.random::<f64>()) / n as f64;
                    p[i] = lo + (hi - lo) * u;
                }
            }
        }
    }
    pts
}
