//! What a chain accepts of its joints, links and tool frame: finite proper rotations,
//! unit axes, and masses, lengths and inertias within the limits below, each failure an
//! [`Error::InvalidParameter`] naming the joint or link.

use super::{ChainJoint, ChainLink};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};

pub(super) fn check_rotation(name: String, r: &Matrix3<f64>) -> Result<()> {
    let err = (r.transpose() * r - Matrix3::identity()).norm();
    if !r.iter().all(|v| v.is_finite()) || err > 1e-9 || r.determinant() <= 0.0 {
        return Err(Error::InvalidParameter {
            name,
            value: err,
            reason: "must be a finite proper rotation matrix (RᵀR = I, det R = +1)",
        });
    }
    Ok(())
}

/// `Ok` if `ok`, else [`Error::InvalidParameter`] for the parameter `name()` (named only
/// on failure) with `value`.
fn require(
    ok: bool, name: impl FnOnce() -> String, value: f64, reason: &'static str,
) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: name(),
            value,
            reason,
        })
    }
}

/// The largest link mass a chain accepts (kg): a thousand tonnes, beyond any robot. A
/// larger one is a typo or a corrupted file, and near the range of `f64` it overflows
/// the dynamics (a URDF mass of 1e308 loaded and gave NaN equilibrium torques).
pub const MASS_LIMIT: f64 = 1e6;
/// The largest magnitude of an inertia tensor entry a chain accepts (kg m²).
pub const INERTIA_LIMIT: f64 = 1e6;
/// The largest magnitude of a length a chain accepts (m): a coordinate of a joint
/// origin, a centre of mass or the tool frame.
pub const LENGTH_LIMIT: f64 = 1e3;

/// `v`, a position (m), finite and within ±[`LENGTH_LIMIT`].
pub(super) fn check_length_vec(name: String, v: &Vector3<f64>) -> Result<()> {
    match v
        .iter()
        .find(|x| !(x.is_finite() && x.abs() <= LENGTH_LIMIT))
    {
        None => Ok(()),
        Some(&value) => Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be finite and within ±1e3 m",
        }),
    }
}

impl ChainJoint {
    pub(super) fn validate(&self) -> Result<()> {
        let j = &self.name;
        check_rotation(
            format!("joint '{j}' origin rotation"),
            &self.origin_rotation,
        )?;
        check_length_vec(
            format!("joint '{j}' origin translation"),
            &self.origin_translation,
        )?;
        let norm = self.axis.norm();
        require(
            norm.is_finite() && (norm - 1.0).abs() <= 1e-9,
            || format!("joint '{j}' axis norm"),
            norm,
            "the axis must be a finite unit vector",
        )
    }
}

impl ChainLink {
    pub(crate) fn validate(&self) -> Result<()> {
        let l = &self.name;
        require(
            self.mass.is_finite() && self.mass > 0.0 && self.mass <= MASS_LIMIT,
            || format!("link '{l}' mass"),
            self.mass,
            "must be finite, > 0 and at most 1e6 kg",
        )?;
        check_length_vec(format!("link '{l}' centre of mass"), &self.com)?;
        let i = &self.inertia;
        if let Some(&value) = i
            .iter()
            .find(|x| !(x.is_finite() && x.abs() <= INERTIA_LIMIT))
        {
            return Err(Error::InvalidParameter {
                name: format!("link '{l}' inertia"),
                value,
                reason: "must be finite and within ±1e6 kg m²",
            });
        }
        let scale = i.norm().max(f64::MIN_POSITIVE);
        let asym = (i - i.transpose()).norm();
        // the entries are finite here, so these comparisons see no NaN
        require(
            asym <= 1e-9 * scale,
            || format!("link '{l}' inertia asymmetry ‖I − Iᵀ‖"),
            asym,
            "the inertia tensor must be symmetric",
        )?;
        let min_eig = i.symmetric_eigenvalues().min();
        require(
            min_eig >= -1e-9 * scale,
            || format!("link '{l}' inertia smallest eigenvalue"),
            min_eig,
            "the inertia tensor must be positive semi-definite",
        )
    }
}
