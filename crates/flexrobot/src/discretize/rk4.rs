//! Classical RK4 sub-step with its exact Jacobian through the stages.
//!
//! $k_1 = f(x)$, $k_2 = f(x + \tfrac h2 k_1)$, $k_3 = f(x + \tfrac h2 k_2)$,
//! $k_4 = f(x + h k_3)$, $x^+ = x + \tfrac h6(k_1 + 2k_2 + 2k_3 + k_4)$.
//!
//! With $K_i = \partial f/\partial x$ and $W_i = \partial f/\partial w$ at stage $i$ and
//! $c = (0, \tfrac h2, \tfrac h2, h)$, the stage derivatives are
//! $D_1 = K_1$, $D_i = K_i(I + c_i D_{i-1})$ and $E_1 = W_1$, $E_i = W_i + c_i K_i E_{i-1}$;
//! then $\Phi = I + \tfrac h6(D_1 + 2D_2 + 2D_3 + D_4)$ and
//! $\Gamma = \tfrac h6(E_1 + 2E_2 + 2E_3 + E_4)$.

use super::DiscreteData;
use crate::error::Result;
use crate::linalg::{add_scaled, gemm};
use crate::robot::Robot;

const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const B: [f64; 4] = [1.0, 2.0, 2.0, 1.0];

/// Advance `d.s` by one RK4 step of size `h`.
pub(crate) fn step(
    robot: &Robot,
    d: &mut DiscreteData,
    h: f64,
    u: &[f64],
    w: Option<&[f64]>,
) -> Result<()> {
    for i in 0..4 {
        d.stage.copy_from(&d.s);
        if i > 0 {
            let (prev, _) = d.k.split_at(i);
            d.stage.axpy(C[i] * h, &prev[i - 1], 1.0);
        }
        robot.dynamics(
            &mut d.robot,
            d.stage.as_slice(),
            u,
            w,
            d.k[i].as_mut_slice(),
        )?;
    }
    for i in 0..4 {
        d.s.axpy(B[i] * h / 6.0, &d.k[i], 1.0);
    }
    Ok(())
}

/// Advance `d.s` by one RK4 step and leave its $\Phi$, $\Gamma$ in `d.phi_step`, `d.gam_step`.
pub(crate) fn step_jacobians(
    robot: &Robot,
    d: &mut DiscreteData,
    h: f64,
    u: &[f64],
    w: Option<&[f64]>,
) -> Result<()> {
    d.phi_step.fill(0.0);
    d.gam_step.fill(0.0);
    for i in 0..4 {
        d.stage.copy_from(&d.s);
        if i > 0 {
            let (prev, _) = d.k.split_at(i);
            d.stage.axpy(C[i] * h, &prev[i - 1], 1.0);
        }
        robot.dynamics_jacobians(
            &mut d.robot,
            d.stage.as_slice(),
            u,
            w,
            d.k[i].as_mut_slice(),
            &mut d.fx,
            Some(&mut d.fw),
        )?;
        // D_i = K_i + c_i K_i D_{i-1},  E_i = W_i + c_i K_i E_{i-1}
        d.d_next.copy_from(&d.fx);
        d.e_next.copy_from(&d.fw);
        if i > 0 {
            gemm(&mut d.d_next, C[i] * h, &d.fx, &d.d_prev, 1.0);
            gemm(&mut d.e_next, C[i] * h, &d.fx, &d.e_prev, 1.0);
        }
        add_scaled(&mut d.phi_step, B[i] * h / 6.0, &d.d_next);
        add_scaled(&mut d.gam_step, B[i] * h / 6.0, &d.e_next);
        std::mem::swap(&mut d.d_prev, &mut d.d_next);
        std::mem::swap(&mut d.e_prev, &mut d.e_next);
    }
    for i in 0..d.phi_step.nrows() {
        d.phi_step[(i, i)] += 1.0;
    }
    for i in 0..4 {
        d.s.axpy(B[i] * h / 6.0, &d.k[i], 1.0);
    }
    Ok(())
}
