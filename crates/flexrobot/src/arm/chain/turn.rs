//! How the frame of a chain's joint turns with its angle ([`JointTurn`]), and its test
//! against the general formula $R\,R_o\,\mathrm{Rot}(a, q)$.

use super::rnea::axis_rotation_sc;
use super::ChainJoint;
use nalgebra::Matrix3;

/// How the frame of a joint turns with it, $R_o\,\mathrm{Rot}(a, q)$, sorted once from
/// the joint so that a pose pass skips what a zero or a one would undo. Industrial
/// URDFs mostly have $R_o = E$ and $a = \pm e_k$ (all six joints of the embedded
/// six-axis robot): then $R\,\mathrm{Rot}(\pm e_k, q)$ keeps column $k$ of $R$ and turns
/// the other two, 12 products where the general $R R_o \mathrm{Rot}(a, q)$ takes 54 and
/// the building of Rot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct JointTurn {
    /// $R_o = E$ exactly (the product with it is skipped; it would change nothing).
    pub(super) origin_is_identity: bool,
    /// `Some((k, ±1))` for $a = \pm e_k$ exactly.
    pub(super) principal: Option<(usize, f64)>,
}

impl JointTurn {
    pub(super) fn of(j: &ChainJoint) -> Self {
        let principal = (0..3).find_map(|k| {
            let others_zero = (0..3).all(|i| i == k || j.axis[i] == 0.0);
            let a = j.axis[k];
            (others_zero && (a == 1.0 || a == -1.0)).then_some((k, a))
        });
        Self {
            origin_is_identity: j.origin_rotation == Matrix3::identity(),
            principal,
        }
    }

    /// $R\,R_o\,\mathrm{Rot}(a, q)$ of the joint `j` this turn was made from, given
    /// $\sin q$ and $\cos q$.
    #[inline(always)]
    pub(super) fn apply(
        &self, j: &ChainJoint, r: &Matrix3<f64>, (s, c): (f64, f64),
    ) -> Matrix3<f64> {
        let ro = if self.origin_is_identity {
            *r
        } else {
            r * j.origin_rotation
        };
        match self.principal {
            // Rot(e_k, θ) takes e_a to c e_a + s e_b and e_b to −s e_a + c e_b, with
            // (k, a, b) cyclic; Rot(−e_k, q) = Rot(e_k, −q)
            Some((k, sign)) => {
                let s = sign * s;
                match k {
                    0 => turn_columns::<1, 2>(&ro, s, c),
                    1 => turn_columns::<2, 0>(&ro, s, c),
                    _ => turn_columns::<0, 1>(&ro, s, c),
                }
            }
            None => ro * axis_rotation_sc(&j.axis, s, c),
        }
    }
}

/// $R\,\mathrm{Rot}(e_k, \theta)$ for $(k, A, B)$ cyclic, given $\sin\theta$ and $\cos\theta$:
/// column $A$ becomes $c R_A + s R_B$, column $B$ becomes $c R_B - s R_A$.
#[inline(always)]
fn turn_columns<const A: usize, const B: usize>(r: &Matrix3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let mut out = *r;
    let (m, o) = (r.as_slice(), out.as_mut_slice());
    for row in 0..3 {
        let (xa, xb) = (m[3 * A + row], m[3 * B + row]);
        o[3 * A + row] = c * xa + s * xb;
        o[3 * B + row] = c * xb - s * xa;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::chain::rnea::axis_rotation;
    use nalgebra::Vector3;

    /// A rotation that is none of the principal ones.
    fn some_rotation(t: f64) -> Matrix3<f64> {
        axis_rotation(&Vector3::new(0.6, -0.48, 0.64), 0.7 + t)
            * axis_rotation(&Vector3::z(), -0.3 * t)
    }

    fn joint(origin_rotation: Matrix3<f64>, axis: Vector3<f64>) -> ChainJoint {
        ChainJoint {
            name: "j".into(),
            origin_rotation,
            origin_translation: Vector3::zeros(),
            axis,
        }
    }

    #[test]
    fn a_joint_turn_is_the_origin_rotation_times_the_axis_rotation() {
        let axes = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
            Vector3::new(0.0, 0.6, 0.8),
        ];
        for (k, a) in axes.iter().enumerate() {
            for origin in [Matrix3::identity(), some_rotation(1.0)] {
                let j = joint(origin, *a);
                let turn = JointTurn::of(&j);
                assert_eq!(turn.origin_is_identity, origin == Matrix3::identity());
                assert_eq!(turn.principal.is_some(), k < 6, "axis {a:?}");
                for q in [-2.5, -0.3, 0.0, 1.1, 3.0] {
                    let r = some_rotation(q);
                    let fast = turn.apply(&j, &r, f64::sin_cos(q));
                    // R R_o Rot(a, q) by the general formula
                    let full = r * origin * axis_rotation(a, q);
                    assert!(
                        (fast - full).amax() <= 4.0 * f64::EPSILON,
                        "axis {a:?}, q {q}: {}",
                        (fast - full).amax()
                    );
                }
            }
        }
    }
}
