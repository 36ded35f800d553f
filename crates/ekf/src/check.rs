//! The checks at the door, defined once for every crate of the workspace: a length, a
//! shape, finite entries — with the name of what was wrong.
//!
//! Each returns an [`Invalid`], which every crate's error converts from (`impl
//! From<Invalid<'_>> for Error`), so that a check reads the same everywhere and `?` turns
//! it into the caller's own structured error:
//!
//! ```
//! use ekf::check::{check_finite_named, check_len};
//! fn step(x: &[f64]) -> ekf::Result<()> {
//!     check_len("x", x, 2)?;
//!     check_finite_named("x", x, |i| ["position", "velocity"][i].to_string())?;
//!     Ok(())
//! }
//! let e = step(&[0.0, f64::NAN]).unwrap_err();
//! assert_eq!(e.to_string(), "x is not finite: velocity (entry 1) is NaN");
//! assert_eq!(step(&[0.0]).unwrap_err().to_string(), "x has length 1, expected length 2");
//! ```
//!
//! The names of matrix entries ([`covariance_entry`], [`jacobian_entry`],
//! [`column_entry`]) are built from the names of the rows and columns, only when a check
//! fails: the common case costs one branch-free pass over the values
//! ([`crate::linalg::all_finite`]).

use crate::linalg::all_finite;
use nalgebra::DMatrix;
use std::fmt;

/// What a check found wrong; converted by `?` into the calling crate's error, which
/// keeps the same fields.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Invalid<'a> {
    /// A vector or matrix has the wrong size.
    #[error("{what} has {got}, expected {expected}")]
    DimensionMismatch {
        /// Which argument.
        what: &'a str,
        /// The size needed, e.g. "length 8".
        expected: String,
        /// The size given.
        got: String,
    },
    /// A value is NaN or infinite.
    #[error("{what} is not finite{}", NonFiniteEntry::of(.name, .index, .value))]
    NonFinite {
        /// Which argument or result.
        what: &'a str,
        /// First offending entry (column-major for matrices).
        index: usize,
        /// What that entry is, e.g. "q̇a of joint 1", if the caller knows.
        name: Option<String>,
        /// Its value.
        value: f64,
    },
    /// A matrix that must be a covariance is not one, as its entries show.
    #[error(transparent)]
    NotCovariance(Box<NotCovariance>),
}

/// What the entries of a matrix that must be a covariance show wrong: the one
/// definition of these errors, which every crate's error holds whole (its
/// `NotCovariance` variant).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NotCovariance {
    /// A covariance has a negative variance on its diagonal (so it is not positive
    /// semi-definite, let alone definite).
    #[error(
        "{what} is not positive {kind}definite: the variance of {name} (row {index}) is {value:e}"
    )]
    NegativeVariance {
        /// Which matrix.
        what: &'static str,
        /// "" or "semi-": what the matrix had to be.
        kind: &'static str,
        /// The diagonal index.
        index: usize,
        /// What that row is, e.g. "q̇a of joint 1".
        name: String,
        /// The variance.
        value: f64,
    },
    /// A covariance is not symmetric; the pair of entries named is the one that differs
    /// most.
    #[error("{what} is not symmetric: entry ({row}, {column}) is {value:e} but ({column}, {row}) is {transposed:e}")]
    NotSymmetric {
        /// Which matrix.
        what: &'static str,
        /// The row of the entry above the diagonal.
        row: usize,
        /// Its column.
        column: usize,
        /// $m_{rc}$.
        value: f64,
        /// $m_{cr}$.
        transposed: f64,
    },
    /// Two rows of a covariance correlate beyond ±1, $m_{ij}^2 > m_{ii} m_{jj}$: their
    /// 2 × 2 block, and so the whole matrix, has a negative eigenvalue.
    #[error(
        "{what} is not positive semi-definite: the covariance of {} and {} is {covariance:e}, \
         beyond √(product of their variances) = {bound:e}",
        .names[0],
        .names[1]
    )]
    CorrelationAboveOne {
        /// Which matrix.
        what: &'static str,
        /// The two rows, $i < j$.
        rows: [usize; 2],
        /// What they are, e.g. "qa of joint 1".
        names: [String; 2],
        /// $m_{ij}$.
        covariance: f64,
        /// $\sqrt{m_{ii} m_{jj}}$.
        bound: f64,
    },
}

/// `impl From<Invalid<'static>> for $error`, for a crate error with a variant of each
/// of [`Invalid`]'s names that keeps its fields as they are (`ekf`'s and `flexrobot`'s):
/// one conversion, written once.
///
/// ```
/// #[derive(Debug)]
/// enum Error {
///     DimensionMismatch { what: &'static str, expected: String, got: String },
///     NonFinite { what: &'static str, index: usize, name: Option<String>, value: f64 },
///     NotCovariance(Box<ekf::check::NotCovariance>),
/// }
/// ekf::impl_from_invalid!(Error);
/// fn check(x: &[f64]) -> Result<(), Error> {
///     Ok(ekf::check::check_len("x", x, 2)?)
/// }
/// assert!(matches!(check(&[1.0]), Err(Error::DimensionMismatch { what: "x", .. })));
/// ```
#[macro_export]
macro_rules! impl_from_invalid {
    ($error:ty) => {
        impl From<$crate::check::Invalid<'static>> for $error {
            fn from(e: $crate::check::Invalid<'static>) -> Self {
                use $crate::check::Invalid;
                match e {
                    Invalid::DimensionMismatch {
                        what,
                        expected,
                        got,
                    } => Self::DimensionMismatch {
                        what,
                        expected,
                        got,
                    },
                    Invalid::NonFinite {
                        what,
                        index,
                        name,
                        value,
                    } => Self::NonFinite {
                        what,
                        index,
                        name,
                        value,
                    },
                    Invalid::NotCovariance(c) => Self::NotCovariance(c),
                }
            }
        }
    };
}

/// The end of every crate's non-finite message: `": {name} (entry {index}) is {value}"`
/// with a name, `" (entry {index} is {value})"` without.
#[derive(Clone, Copy, Debug)]
pub struct NonFiniteEntry<'a> {
    /// What the entry is.
    pub name: Option<&'a str>,
    /// Its index.
    pub index: usize,
    /// Its value.
    pub value: f64,
}

impl<'a> NonFiniteEntry<'a> {
    /// From the fields of a `NonFinite` variant, as an error message's format arguments
    /// see them (by reference).
    pub fn of(name: &'a Option<String>, index: &usize, value: &f64) -> Self {
        Self {
            name: name.as_deref(),
            index: *index,
            value: *value,
        }
    }
}

impl fmt::Display for NonFiniteEntry<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name {
            Some(name) => write!(f, ": {name} (entry {}) is {}", self.index, self.value),
            None => write!(f, " (entry {} is {})", self.index, self.value),
        }
    }
}

/// Check that `v` has length `n`.
#[inline]
pub fn check_len<'a>(what: &'a str, v: &[f64], n: usize) -> Result<(), Invalid<'a>> {
    if v.len() == n {
        Ok(())
    } else {
        Err(Invalid::DimensionMismatch {
            what,
            expected: format!("length {n}"),
            got: format!("length {}", v.len()),
        })
    }
}

/// Check that `m` is `rows × cols`.
#[inline]
pub fn check_shape<'a>(
    what: &'a str, m: &DMatrix<f64>, rows: usize, cols: usize,
) -> Result<(), Invalid<'a>> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(Invalid::DimensionMismatch {
            what,
            expected: format!("shape {rows}×{cols}"),
            got: format!("shape {}×{}", m.nrows(), m.ncols()),
        })
    }
}

/// Check that every entry of `v` is finite; the error gives the first offending entry.
#[inline]
pub fn check_finite<'a>(what: &'a str, v: &[f64]) -> Result<(), Invalid<'a>> {
    if all_finite(v) {
        Ok(())
    } else {
        Err(first_non_finite(what, v, None))
    }
}

/// [`check_finite`] that names the offending entry: `name(i)` says what entry `i` is
/// ("q̇a of joint 1"), called only if the check fails.
#[inline]
pub fn check_finite_named<'a>(
    what: &'a str, v: &[f64], name: impl FnOnce(usize) -> String,
) -> Result<(), Invalid<'a>> {
    if all_finite(v) {
        Ok(())
    } else {
        Err(named_non_finite(what, v, name))
    }
}

#[cold]
#[inline(never)]
fn first_non_finite<'a>(what: &'a str, v: &[f64], name: Option<String>) -> Invalid<'a> {
    let index = v.iter().position(|x| !x.is_finite()).unwrap_or(0);
    Invalid::NonFinite {
        what,
        index,
        name,
        value: v.get(index).copied().unwrap_or(f64::NAN),
    }
}

#[cold]
fn named_non_finite<'a>(
    what: &'a str, v: &[f64], name: impl FnOnce(usize) -> String,
) -> Invalid<'a> {
    let index = v.iter().position(|x| !x.is_finite()).unwrap_or(0);
    first_non_finite(what, v, Some(name(index)))
}

/// Check, without allocating, the conditions on an `n × n` covariance that its entries
/// show: the shape, finite entries, symmetry (to $10^{-9}\max|m_{ij}|$), variances
/// $m_{ii} \ge -10^{-12}\max|m_{ij}|$, and correlations at most one,
/// $m_{ij}^2 \le m_{ii}m_{jj}$ (to rounding). These are necessary for positive
/// semi-definiteness and not sufficient for $n \ge 3$ (a matrix of pairwise correlations
/// −0.9 passes), so that a call per sample stays cheap; `crate::error::check_covariance`
/// decomposes the matrix as well. Rows are named by `name` (called only on failure).
///
/// ```
/// use ekf::check::{check_covariance_entries, Invalid, NotCovariance};
/// let names = |i: usize| ["position", "velocity"][i].to_string();
/// let p = nalgebra::dmatrix![1.0, 3.0; 3.0, 4.0];
/// let e = check_covariance_entries("P", &p, 2, names).unwrap_err();
/// assert!(matches!(
///     &e,
///     Invalid::NotCovariance(c) if matches!(**c, NotCovariance::CorrelationAboveOne { rows: [0, 1], .. })
/// ));
/// assert_eq!(
///     e.to_string(),
///     "P is not positive semi-definite: the covariance of position and velocity is 3e0, \
///      beyond √(product of their variances) = 2e0"
/// );
/// ```
pub fn check_covariance_entries(
    what: &'static str, m: &DMatrix<f64>, n: usize, name: impl Fn(usize) -> String,
) -> Result<(), Invalid<'static>> {
    let scale = check_variances_and_symmetry(what, m, n, false, &name)?;
    for c in 0..n {
        for r in 0..c {
            let covariance = m[(r, c)];
            let bound = (m[(r, r)].max(0.0) * m[(c, c)].max(0.0)).sqrt();
            if covariance.abs() > bound * (1.0 + 1e-9) + 1e-12 * scale {
                return Err(Invalid::NotCovariance(Box::new(
                    NotCovariance::CorrelationAboveOne {
                        what,
                        rows: [r, c],
                        names: [name(r), name(c)],
                        covariance,
                        bound,
                    },
                )));
            }
        }
    }
    Ok(())
}

/// The shape, finite entries, variances at least $-10^{-12}\max|m_{ij}|$ (at least 0
/// with `strict`) and symmetry to $10^{-9}\max|m_{ij}|$ of an `n × n` covariance, without
/// allocating; `Ok` holds $\max|m_{ij}|$ (at least the smallest positive `f64`), the
/// scale of both tolerances.
pub(crate) fn check_variances_and_symmetry(
    what: &'static str, m: &DMatrix<f64>, n: usize, strict: bool, name: &impl Fn(usize) -> String,
) -> Result<f64, Invalid<'static>> {
    check_shape(what, m, n, n)?;
    check_finite_named(what, m.as_slice(), |i| covariance_entry(name, n, i))?;
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let floor = if strict { 0.0 } else { -1e-12 * scale };
    if let Some(index) = (0..n).find(|&i| m[(i, i)] < floor) {
        return Err(Invalid::NotCovariance(Box::new(
            NotCovariance::NegativeVariance {
                what,
                kind: if strict { "" } else { "semi-" },
                index,
                name: name(index),
                value: m[(index, index)],
            },
        )));
    }
    let (mut worst, mut at) = (0.0, (0, 0));
    for c in 0..n {
        for r in 0..c {
            let d = (m[(r, c)] - m[(c, r)]).abs();
            if d > worst {
                (worst, at) = (d, (r, c));
            }
        }
    }
    if worst > 1e-9 * scale {
        let (row, column) = at;
        return Err(Invalid::NotCovariance(Box::new(
            NotCovariance::NotSymmetric {
                what,
                row,
                column,
                value: m[(row, column)],
                transposed: m[(column, row)],
            },
        )));
    }
    Ok(scale)
}

/// The name of the column-major entry `index` of an $n × n$ covariance whose rows and
/// columns are named by `name`: "the variance of q̇a of joint 1" on the diagonal, "the
/// covariance of qa of joint 1 and qm of joint 2" off it.
pub fn covariance_entry(name: impl Fn(usize) -> String, n: usize, index: usize) -> String {
    let (r, c) = (index % n.max(1), index / n.max(1));
    if r == c {
        format!("the variance of {}", name(r))
    } else {
        format!("the covariance of {} and {}", name(r), name(c))
    }
}

/// The name of the column-major entry `index` of a Jacobian with `nrows` rows named by
/// `row` and columns named by `col`: "∂(q̇a of joint 1)/∂(qa of joint 2)".
pub fn jacobian_entry(
    row: impl Fn(usize) -> String, col: impl Fn(usize) -> String, nrows: usize, index: usize,
) -> String {
    let (r, c) = (index % nrows.max(1), index / nrows.max(1));
    format!("∂({})/∂({})", row(r), col(c))
}

/// The name of the column-major entry `index` of a matrix whose columns are separate
/// vectors (a filter's sigma points) with rows named by `row`: "qa of joint 1 in column 3".
pub fn column_entry(row: impl Fn(usize) -> String, nrows: usize, index: usize) -> String {
    let (r, c) = (index % nrows.max(1), index / nrows.max(1));
    format!("{} in column {c}", row(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_entry() {
        assert_eq!(check_finite("v", &[1.0, 2.0]), Ok(()));
        assert_eq!(
            check_finite("v", &[1.0, f64::INFINITY])
                .unwrap_err()
                .to_string(),
            "v is not finite (entry 1 is inf)"
        );
        let e = check_finite_named("P", &[1.0, 0.0, f64::NAN, 1.0], |i| {
            covariance_entry(|k| format!("s{k}"), 2, i)
        });
        assert_eq!(
            e.unwrap_err().to_string(),
            "P is not finite: the covariance of s0 and s1 (entry 2) is NaN"
        );
        let m = DMatrix::<f64>::zeros(2, 3);
        assert_eq!(
            check_shape("A", &m, 2, 2).unwrap_err().to_string(),
            "A has shape 2×3, expected shape 2×2"
        );
        assert_eq!(
            jacobian_entry(|r| format!("r{r}"), |c| format!("c{c}"), 2, 5),
            "∂(r1)/∂(c2)"
        );
        assert_eq!(column_entry(|r| format!("r{r}"), 2, 5), "r1 in column 2");
    }

    #[test]
    fn covariance_entries_are_refused_at_the_entries_that_are_wrong() {
        let name = |i: usize| format!("s{i}");
        // correlations of exactly one and zero variances are admissible
        let ones = DMatrix::from_element(3, 3, 2.0);
        assert_eq!(check_covariance_entries("P", &ones, 3, name), Ok(()));
        assert_eq!(
            check_covariance_entries("P", &DMatrix::zeros(3, 3), 3, name),
            Ok(())
        );
        let mut p = DMatrix::<f64>::identity(3, 3);
        p[(2, 2)] = -0.5;
        assert_eq!(
            check_covariance_entries("P", &p, 3, name),
            Err(Invalid::NotCovariance(Box::new(
                NotCovariance::NegativeVariance {
                    what: "P",
                    kind: "semi-",
                    index: 2,
                    name: "s2".into(),
                    value: -0.5
                }
            )))
        );
        // a rounding-sized negative variance passes
        p[(2, 2)] = -1e-13;
        assert_eq!(check_covariance_entries("P", &p, 3, name), Ok(()));
        let mut p = DMatrix::<f64>::identity(3, 3);
        p[(0, 1)] = 0.1;
        p[(1, 2)] = 0.3;
        let e = check_covariance_entries("P", &p, 3, name).unwrap_err();
        assert!(
            matches!(
                &e,
                Invalid::NotCovariance(c)
                    if matches!(**c, NotCovariance::NotSymmetric { row: 1, column: 2, .. })
            ),
            "the larger difference is named: {e}"
        );
        let mut p = DMatrix::<f64>::identity(3, 3);
        p[(0, 2)] = -1.5;
        p[(2, 0)] = -1.5;
        let e = check_covariance_entries("P", &p, 3, name).unwrap_err();
        assert_eq!(
            e,
            Invalid::NotCovariance(Box::new(NotCovariance::CorrelationAboveOne {
                what: "P",
                rows: [0, 2],
                names: ["s0".into(), "s2".into()],
                covariance: -1.5,
                bound: 1.0
            }))
        );
        // the check is necessary, not sufficient: pairwise correlations of −0.9 pass,
        // though the matrix has a negative eigenvalue (1 − 2·0.9)
        let p = DMatrix::from_fn(3, 3, |r, c| if r == c { 1.0 } else { -0.9 });
        assert!(p.clone().symmetric_eigenvalues().min() < 0.0);
        assert_eq!(check_covariance_entries("P", &p, 3, name), Ok(()));
    }
}
