//! The checks at the door, defined once for every crate of the workspace: a length, a
//! shape, finite entries — with the name of what was wrong.
//!
//! Each returns an [`Invalid`], which every crate's error converts from (`impl
//! From<Invalid<'_>> for Error`), so that a check reads the same everywhere and `?` turns
//! it into the caller's own structured error:
//!
//! ```
//! use ekf::check::{check_finite, check_len};
//! fn step(x: &[f64]) -> ekf::Result<()> {
//!     check_len("x", x, 2)?;
//!     check_finite("x", x)?;
//!     Ok(())
//! }
//! let e = step(&[0.0, f64::NAN]).unwrap_err();
//! assert_eq!(e.to_string(), "x is not finite (entry 1 is NaN)");
//! assert_eq!(step(&[0.0]).unwrap_err().to_string(), "x has length 1, expected length 2");
//! ```
//!
//! The common case costs one branch-free pass over the values
//! ([`crate::linalg::all_finite`]); the offending entry is looked for only when it fails.

use crate::linalg::all_finite;
use nalgebra::DMatrix;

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
    #[error("{what} is not finite (entry {index} is {value})")]
    NonFinite {
        /// Which argument or result.
        what: &'a str,
        /// First offending entry (column-major for matrices).
        index: usize,
        /// Its value.
        value: f64,
    },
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
    what: &'a str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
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
        Err(first_non_finite(what, v))
    }
}

#[cold]
#[inline(never)]
fn first_non_finite<'a>(what: &'a str, v: &[f64]) -> Invalid<'a> {
    let index = v.iter().position(|x| !x.is_finite()).unwrap_or(0);
    Invalid::NonFinite {
        what,
        index,
        value: v.get(index).copied().unwrap_or(f64::NAN),
    }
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
        let m = DMatrix::<f64>::zeros(2, 3);
        assert_eq!(
            check_shape("A", &m, 2, 2).unwrap_err().to_string(),
            "A has shape 2×3, expected shape 2×2"
        );
    }
}
