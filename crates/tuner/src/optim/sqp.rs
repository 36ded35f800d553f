//! A bounded quasi-Newton SQP.
//!
//! At $x_k$ with gradient $g_k$ (finite differences, evaluated in parallel) and the
//! BFGS matrix $B_k$, the step solves the QP (by Clarabel)
//! $$\min_d \tfrac12 d^\top B_k d + g_k^\top d \quad\text{s.t.}\quad lo \le x_k + d \le hi,$$
//! then a backtracking line search accepts $x_k + \alpha d$ at the first $\alpha$ with
//! the Armijo decrease $\phi(x_k + \alpha d) \le \phi(x_k) + c_1 \alpha\, g_k^\top d$ of the
//! merit function $\phi = f + \mu\,\lVert\text{violation}\rVert_1$. With box constraints
//! only, every iterate is feasible, so $\phi = f$. $B$ is updated by Powell's damped
//! BFGS: with $s = x_{k+1} - x_k$, $y = g_{k+1} - g_k$, $r = \theta y + (1-\theta)Bs$ where
//! $\theta = 1$ if $s^\top y \ge 0.2\, s^\top B s$, else $\theta = 0.8\,s^\top Bs/(s^\top Bs - s^\top y)$,
//! so that $B$ stays positive definite on non-convex objectives.
//!
//! With a [`Curvature`] (an objective that is a likelihood or a sum of squares knows its
//! gradient and a Gauss–Newton or Fisher matrix), $g_k$ and $B_k$ come from it at every
//! iterate instead of finite differences and BFGS: a bounded Gauss–Newton (Fisher
//! scoring) method with the same QP step and line search, whose failed steps are damped
//! (Levenberg–Marquardt) rather than ended.

use super::{Bounds, Context, Phase, ProgressFn, StopReason};
use crate::error::{Error, Result};
use crate::qp::solve_box_qp;
use nalgebra::DMatrix;
use std::sync::atomic::AtomicBool;

/// How gradients are approximated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FiniteDifference {
    /// $(f(x+h e_i) - f(x))/h$: $n$ evaluations.
    Forward,
    /// $(f(x+h e_i) - f(x-h e_i))/2h$: $2n$ evaluations (one-sided at a bound).
    Central,
}

/// Settings of the local SQP (defaults in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqpSettings {
    /// Iterations \[100\].
    pub max_iter: usize,
    /// Evaluations of the objective, gradients included \[2000\].
    pub max_evals: usize,
    /// Stop when $\lVert x - P(x - g)\rVert_\infty \le$ `grad_tol` $(1 + |f|)$ [1e-6].
    pub grad_tol: f64,
    /// Stop when the QP step is shorter than this ($\infty$-norm) [1e-8].
    pub step_tol: f64,
    /// Stop when $|Δf| \le$ `f_tol` $(1 + |f|)$ on two iterations in a row [1e-10].
    pub f_tol: f64,
    /// Gradient approximation [`FiniteDifference::Central`].
    pub fd: FiniteDifference,
    /// Difference step $h = $ `fd_step` $\max(1, |x_i|)$ [1e-5].
    pub fd_step: f64,
    /// Length ($\infty$-norm) of the first step, which sets the scale of $B_0$ [1.0].
    pub initial_step: f64,
    /// Armijo constant $c_1$ [1e-4].
    pub armijo: f64,
    /// Backtracking steps before giving up on a direction \[30\].
    pub max_backtracks: usize,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iter: 100,
            max_evals: 2000,
            grad_tol: 1e-6,
            step_tol: 1e-8,
            f_tol: 1e-10,
            fd: FiniteDifference::Central,
            fd_step: 1e-5,
            initial_step: 1.0,
            armijo: 1e-4,
            max_backtracks: 30,
        }
    }
}

impl SqpSettings {
    /// Check every setting is in range.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            ("grad_tol", self.grad_tol),
            ("step_tol", self.step_tol),
            ("f_tol", self.f_tol),
            ("fd_step", self.fd_step),
            ("initial_step", self.initial_step),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidSetting {
                    name,
                    reason: format!("must be finite and > 0, is {v}"),
                });
            }
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return Err(Error::InvalidSetting {
                name: "armijo",
                reason: format!("must be in (0, 0.5), is {}", self.armijo),
            });
        }
        if self.max_evals == 0 || self.max_iter == 0 {
            return Err(Error::InvalidSetting {
                name: "max_evals / max_iter",
                reason: "must be > 0".into(),
            });
        }
        Ok(())
    }
}

/// `x ↦ (∇f(x), B(x))`, or `None` where it cannot be evaluated.
pub type CurvatureFn<'a> = dyn Fn(&[f64]) -> Option<(Vec<f64>, DMatrix<f64>)> + Sync + 'a;

/// The objective's own gradient and curvature at a point (see the module docs):
/// `model(x)` returns $\nabla f(x)$ and a positive semi-definite $B(x)$ (n × n), or
/// `None` where it cannot; each call costs `cost` evaluations of the budget.
pub struct Curvature<'a> {
    /// $x \mapsto (\nabla f(x), B(x))$.
    pub model: &'a CurvatureFn<'a>,
    /// Objective evaluations one call is worth (for the budget and progress).
    pub cost: usize,
}

/// The outcome of one local run.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalResult {
    /// The best point found.
    pub x: Vec<f64>,
    /// $f(x)$.
    pub f: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// Objective evaluations (gradients included).
    pub evaluations: usize,
    /// Why it stopped.
    pub stop: StopReason,
    /// $f$ at the start and after each iteration.
    pub history: Vec<f64>,
}

/// Minimise `f` over `bounds` from `x0` (projected onto the box) with the SQP.
///
/// ```
/// use tuner::optim::{sqp::{minimize_local, SqpSettings}, Bounds, StopReason};
/// let f = |x: &[f64]| (x[0] - 3.0).powi(2) + (x[1] + 0.5).powi(2);
/// let b = Bounds::uniform(2, -1.0, 1.0)?;
/// let r = minimize_local(&f, &b, &[0.0, 0.0], &SqpSettings::default(), None, None)?;
/// assert!((r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] + 0.5).abs() < 1e-5);
/// # Ok::<(), tuner::Error>(())
/// ```
pub fn minimize_local<F: Fn(&[f64]) -> f64 + Sync + ?Sized>(
    f: &F, bounds: &Bounds, x0: &[f64], settings: &SqpSettings, progress: Option<ProgressFn<'_>>,
    cancel: Option<&AtomicBool>,
) -> Result<LocalResult> {
    settings.validate()?;
    bounds.check_point("x0", x0)?;
    let ctx = Context::new(f, cancel, progress);
    Ok(run(&ctx, bounds, x0, settings, 0, None, None))
}

/// [`minimize_local`] stepping by `curvature` (a bounded Gauss–Newton method).
pub fn minimize_local_with<F: Fn(&[f64]) -> f64 + Sync + ?Sized>(
    f: &F, curvature: &Curvature<'_>, bounds: &Bounds, x0: &[f64], settings: &SqpSettings,
    progress: Option<ProgressFn<'_>>, cancel: Option<&AtomicBool>,
) -> Result<LocalResult> {
    settings.validate()?;
    bounds.check_point("x0", x0)?;
    let ctx = Context::new(f, cancel, progress);
    Ok(run(&ctx, bounds, x0, settings, 0, None, Some(curvature)))
}

struct Budget {
    used: usize,
    max: usize,
}

impl Budget {
    fn take(&mut self, k: usize) -> bool {
        if self.used + k > self.max {
            return false;
        }
        self.used += k;
        true
    }
}

/// The SQP loop; `f0` is $f(x_0)$ if already known (the multi-start's samples);
/// `curvature` replaces the finite differences and BFGS.
pub(crate) fn run<F: Fn(&[f64]) -> f64 + Sync + ?Sized>(
    ctx: &Context<'_, F>, bounds: &Bounds, x0: &[f64], s: &SqpSettings, start: usize,
    f0: Option<f64>, curvature: Option<&Curvature<'_>>,
) -> LocalResult {
    let n = bounds.dim();
    let free: Vec<usize> = (0..n).filter(|&i| !bounds.fixed(i)).collect();
    let mut x = x0.to_vec();
    bounds.project(&mut x);
    let mut budget = Budget {
        used: 0,
        max: s.max_evals,
    };
    let mut out = LocalResult {
        x: x.clone(),
        f: f64::INFINITY,
        iterations: 0,
        evaluations: 0,
        stop: StopReason::MaxEvaluations,
        history: Vec::new(),
    };
    macro_rules! finish {
        ($reason:expr) => {{
            out.stop = $reason;
            out.evaluations = budget.used;
            return out;
        }};
    }
    let mut fx = match f0 {
        Some(v) => v,
        None => {
            if !budget.take(1) {
                finish!(StopReason::MaxEvaluations)
            }
            match ctx.eval(&x) {
                Some(v) => v,
                None => finish!(StopReason::Cancelled),
            }
        }
    };
    out.f = fx;
    out.history.push(fx);
    if !fx.is_finite() {
        finish!(StopReason::NoFiniteValue)
    }
    if free.is_empty() {
        finish!(StopReason::GradientTolerance)
    }
    let nf = free.len();
    // the curvature's gradient and B on the free coordinates (a tiny ridge keeps the QP
    // strictly convex where B is only semi-definite)
    let modelled = |x: &[f64], budget: &mut Budget| -> std::result::Result<_, StopReason> {
        let c = curvature.expect("a curvature");
        if ctx.cancelled() {
            return Err(StopReason::Cancelled);
        }
        if !budget.take(c.cost) {
            return Err(StopReason::MaxEvaluations);
        }
        ctx.evaluations
            .fetch_add(c.cost, std::sync::atomic::Ordering::Relaxed);
        let (g, bm) = (c.model)(x).ok_or(StopReason::NoFiniteValue)?;
        let mut b = DMatrix::from_fn(nf, nf, |r, k| bm[(free[r], free[k])]);
        let ridge = 1e-12 * b.diagonal().amax().max(1e-300);
        for k in 0..nf {
            b[(k, k)] += ridge;
        }
        if !(g.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
            return Err(StopReason::NoFiniteValue);
        }
        Ok((g, b))
    };
    let scaled_identity = |g: &[f64]| {
        let gmax = free.iter().map(|&i| g[i].abs()).fold(0.0, f64::max);
        DMatrix::<f64>::identity(nf, nf) * (gmax / s.initial_step).max(1e-12)
    };
    let (mut g, mut b) = if curvature.is_some() {
        match modelled(&x, &mut budget) {
            Ok(gb) => gb,
            Err(r) => finish!(r),
        }
    } else {
        match gradient(ctx, bounds, &free, &x, fx, s, &mut budget) {
            Ok(g) => {
                let b = scaled_identity(&g);
                (g, b)
            }
            Err(r) => finish!(r),
        }
    };
    // B is a scaled identity (BFGS falls back to it), or the curvature's, which a failed
    // step damps instead (Levenberg–Marquardt)
    let mut fresh = true;
    let mut damping = 0.0;
    let mut small = 0;
    // a step that found no descent: damp the curvature's B more, else restart from a
    // scaled identity, else (already fresh) stop
    macro_rules! retry {
        () => {{
            if curvature.is_some() && damp(&mut b, &mut damping) {
                continue;
            }
            if fresh {
                finish!(StopReason::LineSearchFailed)
            }
            b = scaled_identity(&g);
            fresh = true;
            continue;
        }};
    }
    for iter in 0..s.max_iter {
        out.iterations = iter;
        // first-order optimality on the box
        let pg = free
            .iter()
            .map(|&i| (x[i] - (x[i] - g[i]).clamp(bounds.lo[i], bounds.hi[i])).abs())
            .fold(0.0, f64::max);
        if pg <= s.grad_tol * (1.0 + fx.abs()) {
            finish!(StopReason::GradientTolerance)
        }
        let gf: Vec<f64> = free.iter().map(|&i| g[i]).collect();
        let lo: Vec<f64> = free.iter().map(|&i| bounds.lo[i] - x[i]).collect();
        let hi: Vec<f64> = free.iter().map(|&i| bounds.hi[i] - x[i]).collect();
        let d = match solve_box_qp(&b, &gf, &lo, &hi) {
            Ok(d) => d,
            // a QP failure falls back to the projected steepest-descent step
            Err(_) => (0..nf)
                .map(|k| (-gf[k] / b[(k, k)]).clamp(lo[k], hi[k]))
                .collect(),
        };
        // snap the interior-point answer onto bounds it all but reaches (active set)
        let mut d = d;
        for (k, &i) in free.iter().enumerate() {
            let tol = 1e-8 * (bounds.hi[i] - bounds.lo[i]);
            if (d[k] - hi[k]).abs() <= tol {
                d[k] = hi[k];
            } else if (d[k] - lo[k]).abs() <= tol {
                d[k] = lo[k];
            }
        }
        let dmax = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if dmax <= s.step_tol {
            finish!(StopReason::StepTolerance)
        }
        let slope: f64 = d.iter().zip(&gf).map(|(a, b)| a * b).sum();
        if slope >= 0.0 {
            retry!()
        }
        // backtracking line search on the merit function (= f on the box)
        let mut alpha = 1.0;
        let mut accepted = None;
        let mut xn = x.clone();
        for _ in 0..=s.max_backtracks {
            for (k, &i) in free.iter().enumerate() {
                xn[i] = (x[i] + alpha * d[k]).clamp(bounds.lo[i], bounds.hi[i]);
            }
            if !budget.take(1) {
                finish!(StopReason::MaxEvaluations)
            }
            let fnew = match ctx.eval(&xn) {
                Some(v) => v,
                None => finish!(StopReason::Cancelled),
            };
            if fnew <= fx + s.armijo * alpha * slope {
                accepted = Some(fnew);
                break;
            }
            // safeguarded quadratic interpolation of the backtrack
            let next = if fnew.is_finite() {
                let denom = 2.0 * (fnew - fx - slope * alpha);
                if denom > 0.0 {
                    (-slope * alpha * alpha / denom).clamp(0.1 * alpha, 0.5 * alpha)
                } else {
                    0.5 * alpha
                }
            } else {
                0.25 * alpha
            };
            alpha = next;
            if alpha * dmax <= s.step_tol {
                break;
            }
        }
        let Some(fnew) = accepted else { retry!() };
        let next = if curvature.is_some() {
            modelled(&xn, &mut budget).map(|(gn, bn)| (gn, Some(bn)))
        } else {
            gradient(ctx, bounds, &free, &xn, fnew, s, &mut budget).map(|gn| (gn, None))
        };
        let (gn, bn) = match next {
            Ok(v) => v,
            Err(r) => {
                out.x = xn;
                out.f = fnew;
                out.history.push(fnew);
                out.iterations = iter + 1;
                finish!(r)
            }
        };
        if let Some(bn) = bn {
            b = bn;
            damping = 0.0;
        } else {
            // damped BFGS on the free coordinates
            let sv: Vec<f64> = free.iter().map(|&i| xn[i] - x[i]).collect();
            let yv: Vec<f64> = free.iter().map(|&i| gn[i] - g[i]).collect();
            let bs: Vec<f64> = (0..nf)
                .map(|r| (0..nf).map(|c| b[(r, c)] * sv[c]).sum())
                .collect();
            let sbs: f64 = sv.iter().zip(&bs).map(|(a, b)| a * b).sum();
            let sy: f64 = sv.iter().zip(&yv).map(|(a, b)| a * b).sum();
            if sbs > 0.0 && sbs.is_finite() && sy.is_finite() {
                let theta = if sy >= 0.2 * sbs {
                    1.0
                } else {
                    0.8 * sbs / (sbs - sy)
                };
                let rv: Vec<f64> = (0..nf)
                    .map(|k| theta * yv[k] + (1.0 - theta) * bs[k])
                    .collect();
                let sr: f64 = sv.iter().zip(&rv).map(|(a, b)| a * b).sum();
                if sr > 0.0 {
                    if fresh {
                        // Shanno–Phua scaling of the first update
                        let rr: f64 = rv.iter().map(|v| v * v).sum();
                        b = DMatrix::identity(nf, nf) * (rr / sr);
                        let bs2: Vec<f64> = sv.iter().map(|v| v * rr / sr).collect();
                        let sbs2: f64 = sv.iter().zip(&bs2).map(|(a, b)| a * b).sum();
                        bfgs(&mut b, &bs2, sbs2, &rv, sr);
                    } else {
                        bfgs(&mut b, &bs, sbs, &rv, sr);
                    }
                    fresh = false;
                }
            }
        }
        let df = (fx - fnew).abs();
        x = xn;
        fx = fnew;
        g = gn;
        out.x = x.clone();
        out.f = fx;
        out.history.push(fx);
        out.iterations = iter + 1;
        ctx.report(Phase::Local {
            start,
            iteration: iter + 1,
        });
        if df <= s.f_tol * (1.0 + fx.abs()) {
            small += 1;
            if small >= 2 {
                finish!(StopReason::FunctionTolerance)
            }
        } else {
            small = 0;
        }
    }
    finish!(StopReason::MaxIterations)
}

/// Levenberg–Marquardt damping of a curvature's $B$ after a failed step: $B \mathrel{+}=
/// \Delta\mu\,\mathrm{diag}(B)$ with $\mu$ = 1e-3, 1e-2, … (the diagonal as it was before
/// any damping), shortening and turning the next step towards steepest descent;
/// `false` once $\mu$ passes 1e6 (give up).
fn damp(b: &mut DMatrix<f64>, damping: &mut f64) -> bool {
    let next = if *damping == 0.0 {
        1e-3
    } else {
        *damping * 10.0
    };
    if next > 1e6 {
        return false;
    }
    let n = b.nrows();
    for k in 0..n {
        let undamped = b[(k, k)] / (1.0 + *damping);
        b[(k, k)] = undamped * (1.0 + next);
    }
    *damping = next;
    true
}

/// $B \mathrel{+}= r r^\top / s^\top r - (Bs)(Bs)^\top / s^\top B s$.
fn bfgs(b: &mut DMatrix<f64>, bs: &[f64], sbs: f64, r: &[f64], sr: f64) {
    let n = bs.len();
    for i in 0..n {
        for j in 0..n {
            b[(i, j)] += r[i] * r[j] / sr - bs[i] * bs[j] / sbs;
        }
    }
}

/// Finite-difference gradient (0 on fixed coordinates), the points evaluated in
/// parallel and combined by index.
fn gradient<F: Fn(&[f64]) -> f64 + Sync + ?Sized>(
    ctx: &Context<'_, F>, bounds: &Bounds, free: &[usize], x: &[f64], fx: f64, s: &SqpSettings,
    budget: &mut Budget,
) -> std::result::Result<Vec<f64>, StopReason> {
    // per free coordinate: (step up, step down), either may be absent
    let mut plan = Vec::with_capacity(free.len());
    let mut points = Vec::new();
    for &i in free {
        let h = s.fd_step * x[i].abs().max(1.0);
        let up_ok = x[i] + h <= bounds.hi[i];
        let down_ok = x[i] - h >= bounds.lo[i];
        let (up, down) = match s.fd {
            FiniteDifference::Central if up_ok && down_ok => (true, true),
            _ if up_ok => (true, false),
            _ => (false, true),
        };
        let mut idx = (None, None);
        if up {
            let mut p = x.to_vec();
            p[i] += h;
            idx.0 = Some(points.len());
            points.push(p);
        }
        if down {
            let mut p = x.to_vec();
            p[i] -= h;
            idx.1 = Some(points.len());
            points.push(p);
        }
        plan.push((i, h, idx));
    }
    if !budget.take(points.len()) {
        return Err(StopReason::MaxEvaluations);
    }
    let vals = ctx.eval_batch(&points).ok_or(StopReason::Cancelled)?;
    let mut g = vec![0.0; x.len()];
    for (i, h, (up, down)) in plan {
        let fu = up.map(|k| vals[k]).filter(|v| v.is_finite());
        let fd = down.map(|k| vals[k]).filter(|v| v.is_finite());
        g[i] = match (fu, fd) {
            (Some(a), Some(b)) => (a - b) / (2.0 * h),
            (Some(a), None) => (a - fx) / h,
            (None, Some(b)) => (fx - b) / h,
            // both sides diverge: push away from nothing, the line search decides
            (None, None) => 0.0,
        };
    }
    Ok(g)
}
