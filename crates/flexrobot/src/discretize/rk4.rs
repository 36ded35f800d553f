//! Classical RK4 sub-step with its exact Jacobian through the stages.
//!
//! $k_1 = f(x)$, $k_2 = f(x + \tfrac h2 k_1)$, $k_3 = f(x + \tfrac h2 k_2)$,
//! $k_4 = f(x + h k_3)$, $x^+ = x + \tfrac h6(k_1 + 2k_2 + 2k_3 + k_4)$.
//!
//! With $K_i = \partial f/\partial x$ and $W_i = \partial f/\partial w$ at stage $i$ and
//! $c = (0, \tfrac h2, \tfrac h2, h)$, the stage derivatives are
//! $D_1 = K_1$, $D_i = K_i(I + c_i D_{i-1})$ and $E_1 = W_1$, $E_i = W_i + c_i K_i E_{i-1}$;
//! then $\Phi = I + \tfrac h6(D_1 + 2D_2 + 2D_3 + D_4)$ and
//! $\Gamma = \tfrac h6(E_1 + 2E_2 + 2E_3 + E_4)$. The products $K_i D_{i-1}$ and
//! $K_i E_{i-1}$ use the structure of $K_i$ ([`Robot::dynamics_jacobians`]).
//!
//! Parameters $\theta$ held over the step enter as $w$ does, through
//! $\partial f/\partial\theta = W_i S_i$ ([`Robot::parameter_torques`]):
//! $G_1 = W_1S_1$, $G_i = W_iS_i + c_iK_iG_{i-1}$ and
//! $\partial x^+/\partial\theta = \tfrac h6(G_1 + 2G_2 + 2G_3 + G_4)$.

use super::{DiscreteData, ParameterStep};
use crate::error::Result;
use crate::robot::Robot;
use ekf::linalg::{add_scaled, gemm};
use nalgebra::DMatrix;

const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const B: [f64; 4] = [1.0, 2.0, 2.0, 1.0];

/// $q_a$ of the second stage of [`step`] from `x` (length 4N) into `q` (length N):
/// $q_a + C_2 h\,\dot q_a$, the sum [`step`] forms from $k_1$'s first rows (a copy of
/// $\dot q_a$), in the same order, so to the bit the configuration that stage evaluates.
pub(crate) fn second_stage_configuration(h: f64, x: &[f64], q: &mut [f64]) {
    let n = q.len();
    for ((qi, x), k) in q.iter_mut().zip(&x[..n]).zip(&x[2 * n..3 * n]) {
        *qi = x + C[1] * h * k;
    }
}

/// Advance `d.s` by one RK4 step of size `h` (lengths checked by the caller).
pub(crate) fn step(
    robot: &Robot, d: &mut DiscreteData, h: f64, u: &[f64], w: Option<&[f64]>,
) -> Result<()> {
    // on slices: the stage sums are a few entries, too short for nalgebra's generic
    // axpy and copy to pay off
    let s = d.s.as_mut_slice();
    robot.dynamics_unchecked(&mut d.robot, s, u, w, d.k[0].as_mut_slice())?;
    for i in 1..4 {
        let (prev, next) = d.k.split_at_mut(i);
        let (stage, kp) = (d.stage.as_mut_slice(), prev[i - 1].as_slice());
        for ((st, x), k) in stage.iter_mut().zip(s.iter()).zip(kp) {
            *st = x + C[i] * h * k;
        }
        robot.dynamics_unchecked(&mut d.robot, stage, u, w, next[0].as_mut_slice())?;
    }
    // as slices: nalgebra's own iterators step by strides and do not vectorise
    let [k1, k2, k3, k4] = d.k.each_ref().map(|k| k.as_slice());
    for ((((x, a), b), c), e) in s.iter_mut().zip(k1).zip(k2).zip(k3).zip(k4) {
        // the same sum, in the same order, as four axpys
        *x += B[0] * h / 6.0 * a;
        *x += B[1] * h / 6.0 * b;
        *x += B[2] * h / 6.0 * c;
        *x += B[3] * h / 6.0 * e;
    }
    Ok(())
}

/// One RK4 step of size `h` from `x` into `x_next` (lengths checked by the caller): the
/// same sums in the same order as [`step`]. For 4N = 8 the stages live in fixed-size
/// arrays, so their sums unroll and nothing goes through `d.s`.
pub(crate) fn step_into(
    robot: &Robot, d: &mut DiscreteData, h: f64, x: &[f64], u: &[f64], w: Option<&[f64]>,
    x_next: &mut [f64],
) -> Result<()> {
    if let (Ok(x), Ok(x_next)) = (
        <&[f64; 8]>::try_from(x),
        <&mut [f64; 8]>::try_from(&mut x_next[..]),
    ) {
        return step_fixed(robot, d, h, x, u, w, x_next);
    }
    d.s.as_mut_slice().copy_from_slice(x);
    step(robot, d, h, u, w)?;
    x_next.copy_from_slice(d.s.as_slice());
    Ok(())
}

#[inline(always)]
fn step_fixed<const NX: usize>(
    robot: &Robot, d: &mut DiscreteData, h: f64, x: &[f64; NX], u: &[f64], w: Option<&[f64]>,
    x_next: &mut [f64; NX],
) -> Result<()> {
    let mut k = [0.0; NX];
    let mut stage = [0.0; NX];
    robot.dynamics_unchecked(&mut d.robot, x, u, w, &mut k)?;
    // x_next accumulates x + h/6 (k1 + 2k2 + 2k3 + k4), term by term as in `step`
    let mut acc = *x;
    for i in 0..4 {
        if i > 0 {
            for r in 0..NX {
                stage[r] = x[r] + C[i] * h * k[r];
            }
            robot.dynamics_unchecked(&mut d.robot, &stage, u, w, &mut k)?;
        }
        for r in 0..NX {
            acc[r] += B[i] * h / 6.0 * k[r];
        }
    }
    *x_next = acc;
    Ok(())
}

/// Stage `i` of a sensitivity's recursion: `next` holds the stage's own term (the
/// stage Jacobian $K_i$, $W_i$ or $W_i S_i$); add $c_i h\,K_i\,$`prev` to it (after the
/// first stage), accumulate $b_i h/6$ of it into `out`, and keep it as the next stage's
/// `prev`.
#[inline]
fn stage_sensitivity(
    robot: &Robot, fx: &DMatrix<f64>, i: usize, h: f64, prev: &mut DMatrix<f64>,
    next: &mut DMatrix<f64>, out: &mut DMatrix<f64>,
) {
    if i > 0 {
        robot.add_state_jacobian_times(fx, C[i] * h, prev, next);
    }
    add_scaled(out, B[i] * h / 6.0, next);
    std::mem::swap(prev, next);
}

/// Advance `d.s` by one RK4 step and write its $\Phi$ into `phi` (4N × 4N), if
/// given its $\Gamma$ into `gam` (4N × 2N) and, with `par`, its
/// $\partial x^+/\partial\theta$ into `par.out` (4N × p).
pub(crate) fn step_jacobians(
    robot: &Robot, d: &mut DiscreteData, h: f64, u: &[f64], w: Option<&[f64]>,
    phi: &mut DMatrix<f64>, mut gam: Option<&mut DMatrix<f64>>, mut par: Option<ParameterStep<'_>>,
) -> Result<()> {
    phi.fill(0.0);
    if let Some(gam) = gam.as_deref_mut() {
        gam.fill(0.0);
    }
    if let Some(p) = par.as_mut() {
        p.out.fill(0.0);
    }
    let want_w = gam.is_some() || par.is_some();
    for i in 0..4 {
        d.stage.copy_from(&d.s);
        if i > 0 {
            let (prev, _) = d.k.split_at(i);
            d.stage.axpy(C[i] * h, &prev[i - 1], 1.0);
        }
        robot.dynamics_jacobians_unchecked(
            &mut d.robot,
            d.stage.as_slice(),
            u,
            w,
            d.k[i].as_mut_slice(),
            &mut d.fx,
            want_w.then_some(&mut d.fw),
        )?;
        // D_i = K_i + c_i K_i D_{i-1},  E_i = W_i + c_i K_i E_{i-1}
        d.d_next.copy_from(&d.fx);
        stage_sensitivity(robot, &d.fx, i, h, &mut d.d_prev, &mut d.d_next, phi);
        if let Some(gam) = gam.as_deref_mut() {
            d.e_next.copy_from(&d.fw);
            stage_sensitivity(robot, &d.fx, i, h, &mut d.e_prev, &mut d.e_next, gam);
        }
        if let Some(p) = par.as_mut() {
            // G_i = W_i S_i + c_i K_i G_{i-1}
            let pd = &mut *p.data;
            robot.parameter_torques(d.stage.as_slice(), d.k[i].as_slice(), p.params, &mut pd.s);
            gemm(&mut pd.g_next, 1.0, &d.fw, &pd.s, 0.0);
            stage_sensitivity(robot, &d.fx, i, h, &mut pd.g_prev, &mut pd.g_next, p.out);
        }
    }
    for i in 0..phi.nrows() {
        phi[(i, i)] += 1.0;
    }
    for i in 0..4 {
        d.s.axpy(B[i] * h / 6.0, &d.k[i], 1.0);
    }
    Ok(())
}
