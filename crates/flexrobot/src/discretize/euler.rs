//! Forward Euler sub-step: $x^+ = x + h f(x,u,w)$, $\Phi = I + h\,\partial f/\partial x$,
//! $\Gamma = h\,\partial f/\partial w$ and, for parameters held over the step,
//! $\partial x^+/\partial\theta = h\,(\partial f/\partial w)\,S$ ([`Robot::parameter_torques`]).

use super::{DiscreteData, ParameterStep};
use crate::error::Result;
use crate::robot::Robot;
use ekf::linalg::gemm;
use nalgebra::DMatrix;

/// Advance `d.s` by one Euler step of size `h` (lengths checked by the caller).
pub(crate) fn step(
    robot: &Robot, d: &mut DiscreteData, h: f64, u: &[f64], w: Option<&[f64]>,
) -> Result<()> {
    robot.dynamics_unchecked(&mut d.robot, d.s.as_slice(), u, w, d.k[0].as_mut_slice())?;
    d.s.axpy(h, &d.k[0], 1.0);
    Ok(())
}

/// Advance `d.s` by one Euler step and write its $\Phi$ into `phi` (4N × 4N), if
/// given its $\Gamma$ into `gam` (4N × 2N) and, with `par`, its
/// $\partial x^+/\partial\theta$ into `par.out` (4N × p).
pub(crate) fn step_jacobians(
    robot: &Robot, d: &mut DiscreteData, h: f64, u: &[f64], w: Option<&[f64]>,
    phi: &mut DMatrix<f64>, gam: Option<&mut DMatrix<f64>>, par: Option<ParameterStep<'_>>,
) -> Result<()> {
    // ∂f/∂x and ∂f/∂w straight into Φ and Γ, then scaled there
    let mut gam = gam;
    robot.dynamics_jacobians_unchecked(
        &mut d.robot,
        d.s.as_slice(),
        u,
        w,
        d.k[0].as_mut_slice(),
        phi,
        if par.is_some() {
            Some(&mut d.fw)
        } else {
            gam.as_deref_mut()
        },
    )?;
    if let Some(p) = par {
        robot.parameter_torques(d.s.as_slice(), d.k[0].as_slice(), p.params, &mut p.data.s);
        gemm(p.out, h, &d.fw, &p.data.s, 0.0);
        if let Some(gam) = gam.as_deref_mut() {
            gam.copy_from(&d.fw);
        }
    }
    d.s.axpy(h, &d.k[0], 1.0);
    phi.scale_mut(h);
    for i in 0..phi.nrows() {
        phi[(i, i)] += 1.0;
    }
    if let Some(gam) = gam {
        gam.scale_mut(h);
    }
    Ok(())
}
