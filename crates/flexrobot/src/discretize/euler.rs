//! Forward Euler sub-step: $x^+ = x + h f(x,u,w)$, $\Phi = I + h\,\partial f/\partial x$,
//! $\Gamma = h\,\partial f/\partial w$.

use super::DiscreteData;
use crate::error::Result;
use crate::robot::Robot;

/// Advance `d.s` by one Euler step of size `h`.
pub(crate) fn step(
    robot: &Robot,
    d: &mut DiscreteData,
    h: f64,
    u: &[f64],
    w: Option<&[f64]>,
) -> Result<()> {
    robot.dynamics(&mut d.robot, d.s.as_slice(), u, w, d.k[0].as_mut_slice())?;
    d.s.axpy(h, &d.k[0], 1.0);
    Ok(())
}

/// Advance `d.s` by one Euler step and leave its $\Phi$, $\Gamma$ in `d.phi_step`, `d.gam_step`.
pub(crate) fn step_jacobians(
    robot: &Robot,
    d: &mut DiscreteData,
    h: f64,
    u: &[f64],
    w: Option<&[f64]>,
) -> Result<()> {
    robot.dynamics_jacobians(
        &mut d.robot,
        d.s.as_slice(),
        u,
        w,
        d.k[0].as_mut_slice(),
        &mut d.fx,
        Some(&mut d.fw),
    )?;
    d.s.axpy(h, &d.k[0], 1.0);
    d.phi_step.copy_from(&d.fx);
    d.phi_step.scale_mut(h);
    for i in 0..d.phi_step.nrows() {
        d.phi_step[(i, i)] += 1.0;
    }
    d.gam_step.copy_from(&d.fw);
    d.gam_step.scale_mut(h);
    Ok(())
}
