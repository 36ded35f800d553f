//! Bounded minimisation of an expensive objective: a quasi-Newton SQP
//! ([`sqp::minimize_local`]) and a seeded multi-start around it
//! ([`multistart::minimize`]).
//!
//! The objective is any `Fn(&[f64]) -> f64 + Sync`; a value that is NaN or $+\infty$
//! (e.g. a diverging filter) is treated as $+\infty$, never as an error. Evaluations run in
//! parallel (rayon) and are collected by index, so a seed gives the same result whatever
//! the thread schedule.

pub mod multistart;
pub mod sqp;

use crate::error::{Error, Result};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// A box $lo \le x \le hi$ (finite, $lo_i \le hi_i$; $lo_i = hi_i$ fixes $x_i$).
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
}

impl Bounds {
    /// Validated: same lengths, finite, `lo <= hi`.
    pub fn new(lo: Vec<f64>, hi: Vec<f64>) -> Result<Self> {
        if lo.is_empty() {
            return Err(Error::EmptyData { what: "bounds" });
        }
        ekf::check::check_len("hi", &hi, lo.len())?;
        for i in 0..lo.len() {
            if !(lo[i].is_finite() && hi[i].is_finite() && lo[i] <= hi[i]) {
                return Err(Error::InvalidBounds {
                    index: i,
                    lo: lo[i],
                    hi: hi[i],
                });
            }
        }
        Ok(Self { lo, hi })
    }

    /// The same interval `[lo, hi]` for each of `n` coordinates.
    pub fn uniform(n: usize, lo: f64, hi: f64) -> Result<Self> {
        Self::new(vec![lo; n], vec![hi; n])
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// Whether coordinate `i` is fixed (`lo == hi`).
    pub fn fixed(&self, i: usize) -> bool {
        self.lo[i] == self.hi[i]
    }

    /// `x` projected onto the box.
    pub fn project(&self, x: &mut [f64]) {
        for i in 0..x.len() {
            x[i] = x[i].clamp(self.lo[i], self.hi[i]);
        }
    }

    /// $\max_i |a_i - b_i| / (hi_i - lo_i)$ over the free coordinates.
    pub fn scaled_distance(&self, a: &[f64], b: &[f64]) -> f64 {
        (0..a.len())
            .filter(|&i| !self.fixed(i))
            .map(|i| (a[i] - b[i]).abs() / (self.hi[i] - self.lo[i]))
            .fold(0.0, f64::max)
    }

    pub(crate) fn check_point(&self, what: &str, x: &[f64]) -> Result<()> {
        ekf::check::check_len(what, x, self.dim())?;
        Ok(ekf::check::check_finite(what, x)?)
    }
}

/// Why a minimisation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum StopReason {
    /// The projected gradient is below `grad_tol` (first-order optimality on the box).
    GradientTolerance,
    /// The step was below `step_tol`.
    StepTolerance,
    /// The objective changed by less than `f_tol` (relative) twice in a row.
    FunctionTolerance,
    /// `max_iter` iterations.
    MaxIterations,
    /// The evaluation budget is used up.
    MaxEvaluations,
    /// The cancellation flag was set; the best point so far is returned.
    Cancelled,
    /// No step along the quasi-Newton direction (nor steepest descent) decreased the
    /// merit function.
    LineSearchFailed,
    /// The objective is $+\infty$ (or NaN) at the start and at every sample.
    NoFiniteValue,
}

impl StopReason {
    /// Whether the stop is a convergence test (not a budget, a failure or a cancel).
    pub fn converged(self) -> bool {
        matches!(
            self,
            StopReason::GradientTolerance
                | StopReason::StepTolerance
                | StopReason::FunctionTolerance
        )
    }
}

/// What the optimiser is doing when it reports progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The derivative-free sampling of the multi-start.
    Global,
    /// Local run `start` at iteration `iteration`.
    Local {
        /// Index of the local run.
        start: usize,
        /// Its SQP iteration.
        iteration: usize,
    },
}

/// "global search", or "local run 2, iteration 5": what a progress line says.
impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Global => write!(f, "global search"),
            Phase::Local { start, iteration } => {
                write!(f, "local run {start}, iteration {iteration}")
            }
        }
    }
}

/// Reported to the `progress` callback after each batch of evaluations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Evaluations so far (all runs).
    pub evaluations: usize,
    /// Best objective value so far (all runs).
    pub best: f64,
    /// Where.
    pub phase: Phase,
}

/// A progress callback.
pub type ProgressFn<'a> = &'a (dyn Fn(&Progress) + Sync);

/// Shared counters of one optimisation: evaluations, best value, the cancel flag.
pub(crate) struct Context<'a, F: ?Sized> {
    pub f: &'a F,
    pub evaluations: AtomicUsize,
    best: Mutex<f64>,
    pub cancel: Option<&'a AtomicBool>,
    pub progress: Option<ProgressFn<'a>>,
}

impl<'a, F: Fn(&[f64]) -> f64 + Sync + ?Sized> Context<'a, F> {
    pub fn new(f: &'a F, cancel: Option<&'a AtomicBool>, progress: Option<ProgressFn<'a>>) -> Self {
        Self {
            f,
            evaluations: AtomicUsize::new(0),
            best: Mutex::new(f64::INFINITY),
            cancel,
            progress,
        }
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// One evaluation, `None` if cancelled before it; NaN becomes $+\infty$.
    pub fn eval(&self, x: &[f64]) -> Option<f64> {
        if self.cancelled() {
            return None;
        }
        let mut v = (self.f)(x);
        if v.is_nan() {
            v = f64::INFINITY;
        }
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let mut b = self.best.lock().unwrap_or_else(|e| e.into_inner());
        if v < *b {
            *b = v;
        }
        Some(v)
    }

    /// Evaluate all points in parallel, results by index; `None` if cancelled.
    pub fn eval_batch(&self, xs: &[Vec<f64>]) -> Option<Vec<f64>> {
        let r: Vec<Option<f64>> = xs.par_iter().map(|x| self.eval(x)).collect();
        r.into_iter().collect()
    }

    pub fn report(&self, phase: Phase) {
        if let Some(p) = self.progress {
            let best = *self.best.lock().unwrap_or_else(|e| e.into_inner());
            p(&Progress {
                evaluations: self.evaluations.load(Ordering::Relaxed),
                best,
                phase,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Phase;

    #[test]
    fn a_phase_reads_as_words() {
        assert_eq!(Phase::Global.to_string(), "global search");
        let local = Phase::Local {
            start: 2,
            iteration: 5,
        };
        assert_eq!(local.to_string(), "local run 2, iteration 5");
    }
}
