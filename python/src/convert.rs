//! NumPy ⇄ Rust: checked input arrays, the batch loop over rows with the GIL released,
//! and row-major output arrays.
//!
//! Every model function accepts one sample (1-D inputs) or a batch (2-D inputs, one row
//! per sample); [`map_rows`] checks the shapes and values once, then loops in Rust.

use crate::errors::{to_py, DTypeError, NonFiniteError, ParameterError, ShapeError};
use flexrobot::{Robot, Scheme};
use nalgebra::DMatrix;
use numpy::ndarray::{Array2, Array3, ArrayD, ArrayViewD, IxDyn};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray2, PyArray3, PyArrayDescrMethods, PyArrayDyn,
    PyArrayLikeDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyOverflowError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

/// An input array: anything NumPy turns into `float64` without losing a value — bool,
/// integer and float arrays of any width, lists of numbers, object arrays of numbers.
///
/// What it cannot be (strings, complex values, objects that are not numbers, ragged
/// lists) is not refused while Python binds the arguments, where the error could not
/// name the argument, but kept: the first use, [`Arr::view`], raises the named error
/// ([`DTypeError`], or [`ShapeError`] for a ragged list) with the argument's name.
pub(crate) struct Arr<'py>(Result<PyArrayLikeDyn<'py, f64, AllowTypeChange>, NotReal>);

/// Why an argument is not an array of real numbers.
enum NotReal {
    /// Values that are not real numbers: the reason, e.g. "has complex values".
    DType(String),
    /// Not a rectangular array at all (a ragged list): NumPy's reason.
    Ragged(String),
}

impl<'py> FromPyObject<'py> for Arr<'py> {
    fn extract_bound(ob: &Bound<'py, PyAny>) -> PyResult<Self> {
        // a float64 array, the common case, without a detour
        if ob.downcast::<PyArrayDyn<f64>>().is_ok() {
            return Ok(Arr(Ok(ob.extract()?)));
        }
        let py = ob.py();
        static AS_ARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
        let as_array = AS_ARRAY
            .get_or_try_init(py, || {
                py.import("numpy")?.getattr("asarray").map(Into::into)
            })?
            .bind(py);
        let arr = match as_array.call1((ob,)) {
            Ok(a) => a,
            Err(e) => return Ok(Arr(Err(NotReal::Ragged(e.value(py).to_string())))),
        };
        let Ok(untyped) = arr.downcast::<PyUntypedArray>() else {
            return Ok(Arr(Err(NotReal::DType("is not an array".into()))));
        };
        let dtype = untyped.dtype();
        // bool, signed and unsigned integers, floats; objects are tried one by one.
        // Complex values would lose their imaginary part (NumPy only warns), and
        // strings would be parsed as numbers: neither is an array of real numbers.
        match dtype.kind() {
            b'b' | b'i' | b'u' | b'f' | b'O' => {}
            b'c' => return Ok(Arr(Err(NotReal::DType("has complex values".into())))),
            _ => {
                let name = dtype.str().map(|s| s.to_string()).unwrap_or_default();
                return Ok(Arr(Err(NotReal::DType(format!("has dtype {name}")))));
            }
        }
        Ok(Arr(arr.extract().map_err(|e| {
            NotReal::DType(format!(
                "holds values that are not real numbers ({})",
                e.value(py)
            ))
        })))
    }
}

impl Arr<'_> {
    /// The values, or the named error of an argument that is not an array of real
    /// numbers.
    pub(crate) fn view(&self, name: &str) -> PyResult<ArrayViewD<'_, f64>> {
        match &self.0 {
            Ok(a) => Ok(a.as_array()),
            Err(NotReal::DType(why)) => Err(DTypeError(format!(
                "{name} {why}; expected real numbers (float64, or anything NumPy converts to it without loss)"
            ))),
            Err(NotReal::Ragged(why)) => Err(ShapeError(format!(
                "{name} is not a rectangular array: {why}"
            ))),
        }
    }
}
/// An output array of any dimension.
pub(crate) type Out<'py> = Bound<'py, PyArrayDyn<f64>>;
/// A 2-D output array.
pub(crate) type Mat<'py> = Bound<'py, PyArray2<f64>>;

/// A shape as NumPy prints it: `(7,)`, `(3, 8)`.
pub(crate) fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// An input of a batched function, with the row width the model needs.
pub(crate) struct Input<'a> {
    name: &'static str,
    view: ArrayViewD<'a, f64>,
    width: usize,
}

impl<'a> Input<'a> {
    pub(crate) fn new(name: &'static str, arr: &'a Arr<'_>, width: usize) -> PyResult<Self> {
        Ok(Self {
            name,
            view: arr.view(name)?,
            width,
        })
    }
}

/// The inputs `x` (4N), `u` (N) and, if given, `w` (2N) of the model's functions.
pub(crate) fn state_inputs<'a>(
    r: &Robot, x: &'a Arr<'_>, u: &'a Arr<'_>, w: Option<&'a Arr<'_>>,
) -> PyResult<Vec<Input<'a>>> {
    let mut inputs = vec![
        Input::new("x", x, r.n_state())?,
        Input::new("u", u, r.n_input())?,
    ];
    if let Some(w) = w {
        inputs.push(Input::new("w", w, r.n_disturbance())?);
    }
    Ok(inputs)
}

/// How many rows a set of inputs has, and whether they are batched (2-D).
fn batch_shape(inputs: &[Input<'_>]) -> PyResult<(bool, usize)> {
    let first = &inputs[0];
    let batched = first.view.ndim() == 2;
    let rows = if batched { first.view.shape()[0] } else { 1 };
    for i in inputs {
        let shape = i.view.shape();
        let ok = match (batched, i.view.ndim()) {
            (false, 1) => shape[0] == i.width,
            (true, 2) => shape[0] == rows && shape[1] == i.width,
            _ => false,
        };
        if !ok {
            let expected = if !batched {
                format!("({},) or (M, {})", i.width, i.width)
            } else if std::ptr::eq(i, first) {
                format!("(M, {})", i.width)
            } else {
                format!("({rows}, {}), as many rows as {}", i.width, first.name)
            };
            return Err(ShapeError(format!(
                "{} has shape {}, expected {expected}",
                i.name,
                fmt_shape(shape)
            )));
        }
        if let Some((k, v)) = i.view.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            let at = if batched {
                format!("row {}, column {}", k / i.width, k % i.width)
            } else {
                format!("entry {k}")
            };
            return Err(NonFiniteError(format!(
                "{} is not finite at {at} ({v})",
                i.name
            )));
        }
    }
    Ok((batched, rows))
}

/// One output of a batched function: a vector or a matrix per row.
#[derive(Clone, Copy)]
pub(crate) enum Shape {
    /// A scalar per row.
    Scalar,
    /// A vector of this length per row.
    Vector(usize),
    /// A matrix per row (written row-major, NumPy's order).
    Matrix(usize, usize),
}

impl Shape {
    fn dims(self) -> Vec<usize> {
        match self {
            Shape::Scalar => vec![],
            Shape::Vector(n) => vec![n],
            Shape::Matrix(r, c) => vec![r, c],
        }
    }
}

/// The per-row output buffers `f` writes: one slice per output (a matrix row-major).
pub(crate) struct RowOut<'a>(&'a mut [Vec<f64>]);

impl RowOut<'_> {
    /// Output `k` as a slice.
    pub(crate) fn vec(&mut self, k: usize) -> &mut [f64] {
        &mut self.0[k]
    }
    /// Write the matrix `m` into output `k` (row-major).
    pub(crate) fn mat(&mut self, k: usize, m: &DMatrix<f64>) {
        let c = m.ncols();
        let out = &mut self.0[k];
        for i in 0..m.nrows() {
            for j in 0..c {
                out[i * c + j] = m[(i, j)];
            }
        }
    }
    /// Outputs `a` and `b` (`a < b`) at once, both as slices.
    pub(crate) fn pair(&mut self, a: usize, b: usize) -> (&mut [f64], &mut [f64]) {
        let (lo, hi) = self.0.split_at_mut(b);
        (&mut lo[a], &mut hi[0])
    }
}

/// Evaluate `f` on every row of `inputs` with the GIL released, into `outputs`; the
/// error of row r names the row when the inputs are batched.
pub(crate) fn map_rows<'py, W: Send>(
    py: Python<'py>, inputs: &[Input<'_>], outputs: &[Shape], mut ws: W,
    f: impl Fn(&mut W, &[Vec<f64>], &mut RowOut<'_>) -> flexrobot::Result<()> + Send + Sync,
) -> PyResult<Vec<Out<'py>>> {
    let (batched, rows) = batch_shape(inputs)?;
    let dims: Vec<Vec<usize>> = outputs.iter().map(|s| s.dims()).collect();
    let sizes: Vec<usize> = dims.iter().map(|d| d.iter().product()).collect();
    let result = py.detach(|| {
        let mut row_in: Vec<Vec<f64>> = inputs.iter().map(|i| vec![0.0; i.width]).collect();
        let mut row_out: Vec<Vec<f64>> = sizes.iter().map(|&s| vec![0.0; s]).collect();
        let mut all: Vec<Vec<f64>> = sizes
            .iter()
            .map(|&s| Vec::with_capacity(s * rows))
            .collect();
        for r in 0..rows {
            for (buf, inp) in row_in.iter_mut().zip(inputs) {
                for (k, b) in buf.iter_mut().enumerate() {
                    *b = if batched {
                        inp.view[[r, k]]
                    } else {
                        inp.view[[k]]
                    };
                }
            }
            f(&mut ws, &row_in, &mut RowOut(&mut row_out)).map_err(|e| (r, e))?;
            for (a, o) in all.iter_mut().zip(&row_out) {
                a.extend_from_slice(o);
            }
        }
        Ok::<_, (usize, flexrobot::Error)>(all)
    });
    let all = result.map_err(|(r, e)| to_py(e, batched.then_some(r)))?;
    all.into_iter()
        .zip(dims)
        .map(|(v, shape)| {
            let mut full = Vec::with_capacity(shape.len() + 1);
            if batched {
                full.push(rows);
            }
            full.extend_from_slice(&shape);
            array(py, &full, v)
        })
        .collect()
}

/// [`map_rows`] with a single output.
pub(crate) fn map_rows_one<'py, W: Send>(
    py: Python<'py>, inputs: &[Input<'_>], output: Shape, ws: W,
    f: impl Fn(&mut W, &[Vec<f64>], &mut RowOut<'_>) -> flexrobot::Result<()> + Send + Sync,
) -> PyResult<Out<'py>> {
    let mut out = map_rows(py, inputs, &[output], ws, f)?;
    Ok(out.remove(0))
}

/// [`map_rows`] with a single matrix output: `f` fills a `rows × cols` matrix per row,
/// held in the workspace next to `ws`.
pub(crate) fn map_rows_matrix<'py, W: Send>(
    py: Python<'py>, inputs: &[Input<'_>], (rows, cols): (usize, usize), ws: W,
    f: impl Fn(&mut W, &[Vec<f64>], &mut DMatrix<f64>) -> flexrobot::Result<()> + Send + Sync,
) -> PyResult<Out<'py>> {
    let ws = (ws, DMatrix::zeros(rows, cols));
    map_rows_one(py, inputs, Shape::Matrix(rows, cols), ws, |(w, m), i, o| {
        f(w, i, m)?;
        o.mat(0, m);
        Ok(())
    })
}

/// A NumPy array of `shape` from row-major `data` (whose length the caller made right).
pub(crate) fn array<'py>(py: Python<'py>, shape: &[usize], data: Vec<f64>) -> PyResult<Out<'py>> {
    ArrayD::from_shape_vec(IxDyn(shape), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("output shape: {e}")))
}

/// `(M, cols)` from row-major data of `M · cols` values.
pub(crate) fn rows_array<'py>(py: Python<'py>, data: Vec<f64>, cols: usize) -> Mat<'py> {
    let m = data.len().checked_div(cols).unwrap_or(0);
    Array2::from_shape_vec((m, cols), data)
        .unwrap_or_else(|_| Array2::zeros((0, cols)))
        .into_pyarray(py)
}

/// `(M, a, b)` from row-major data of `M · a · b` values.
pub(crate) fn stack_array<'py>(
    py: Python<'py>, data: Vec<f64>, a: usize, b: usize,
) -> Bound<'py, PyArray3<f64>> {
    let m = data.len().checked_div(a * b).unwrap_or(0);
    Array3::from_shape_vec((m, a, b), data)
        .unwrap_or_else(|_| Array3::zeros((0, a, b)))
        .into_pyarray(py)
}

/// Column-major per-sample matrices (M · n · n) into row-major (M, n, n) order.
pub(crate) fn per_sample_row_major(v: &[f64], n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    for m in v.chunks(n * n) {
        for r in 0..n {
            for c in 0..n {
                out.push(m[c * n + r]);
            }
        }
    }
    out
}

/// An nalgebra matrix as a NumPy array.
pub(crate) fn mat<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Mat<'py> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A finite `rows × cols` matrix named `name`.
pub(crate) fn matrix_from(
    name: &'static str, a: &Arr<'_>, rows: usize, cols: usize,
) -> PyResult<DMatrix<f64>> {
    let v = a.view(name)?;
    if v.shape() != [rows, cols] {
        return Err(ShapeError(format!(
            "{name} has shape {}, expected ({rows}, {cols})",
            fmt_shape(v.shape())
        )));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(NonFiniteError(format!("{name} is not finite ({x})")));
    }
    Ok(DMatrix::from_fn(rows, cols, |i, j| v[[i, j]]))
}

/// The first value of `data` that is not allowed: any that is not finite, or where
/// `nan_ok` (a missing measurement) any that is infinite.
fn first_bad(data: &[f64], nan_ok: bool) -> Option<usize> {
    data.iter().position(|x| {
        if nan_ok {
            x.is_infinite()
        } else {
            !x.is_finite()
        }
    })
}

/// What the error about a bad value adds where NaN is allowed.
fn nan_note(nan_ok: bool) -> &'static str {
    if nan_ok {
        "; NaN marks a missing measurement, ±inf is not allowed"
    } else {
        ""
    }
}

/// The rows of a 2-D array with `cols` columns, row-major, checked; NaN is allowed
/// (a missing measurement) where `nan_ok`, ±inf never.
pub(crate) fn rows_of(
    name: &'static str, a: &Arr<'_>, cols: usize, nan_ok: bool,
) -> PyResult<(usize, Vec<f64>)> {
    let v = a.view(name)?;
    let shape = v.shape().to_vec();
    if shape.len() != 2 || shape[1] != cols {
        return Err(ShapeError(format!(
            "{name} has shape {}, expected (M, {cols})",
            fmt_shape(&shape)
        )));
    }
    let data: Vec<f64> = v.iter().copied().collect();
    if let Some(k) = first_bad(&data, nan_ok) {
        return Err(NonFiniteError(format!(
            "{name} is not finite at row {}, column {} ({}){}",
            k / cols,
            k % cols,
            data[k],
            nan_note(nan_ok)
        )));
    }
    Ok((shape[0], data))
}

/// [`rows_of`] for an array of a log that must have `m` rows, as many as its `u` has.
pub(crate) fn rows_like_u(
    name: &'static str, a: &Arr<'_>, cols: usize, nan_ok: bool, m: usize,
) -> PyResult<Vec<f64>> {
    let (rows, data) = rows_of(name, a, cols, nan_ok)?;
    if rows != m {
        return Err(ShapeError(format!("{name} has {rows} rows but u has {m}")));
    }
    Ok(data)
}

/// [`rows_of`] for `u` and `z` of one log, which must have the same number of rows.
pub(crate) fn log_of(
    robot: &Robot, u: &Arr<'_>, z: &Arr<'_>,
) -> PyResult<(usize, Vec<f64>, Vec<f64>)> {
    let (m, u) = rows_of("u", u, robot.n_input(), false)?;
    let z = rows_like_u("z", z, robot.n_measurement(), true, m)?;
    Ok((m, u, z))
}

/// A point given as any sequence of `N` numbers (a tuple, a list, a NumPy array), as the
/// core takes it; another length is a [`ShapeError`] that names the argument.
pub(crate) fn point<const N: usize>(name: &str, v: &[f64]) -> PyResult<[f64; N]> {
    <[f64; N]>::try_from(v).map_err(|_| {
        ShapeError(format!(
            "{name} has length {}, expected length {N}",
            v.len()
        ))
    })
}

/// A vector of length `n`, checked as [`rows_of`] checks rows: NaN is allowed (a
/// missing measurement) where `nan_ok`, ±inf never.
pub(crate) fn vector_of(
    name: &'static str, a: &Arr<'_>, n: usize, nan_ok: bool,
) -> PyResult<Vec<f64>> {
    let v = a.view(name)?;
    if v.shape() != [n] {
        return Err(ShapeError(format!(
            "{name} has shape {}, expected ({n},)",
            fmt_shape(v.shape())
        )));
    }
    let data: Vec<f64> = v.iter().copied().collect();
    if let Some(k) = first_bad(&data, nan_ok) {
        return Err(NonFiniteError(format!(
            "{name} is not finite at entry {k} ({}){}",
            data[k],
            nan_note(nan_ok)
        )));
    }
    Ok(data)
}

/// "euler" or "rk4".
pub(crate) fn parse_scheme(s: &str) -> PyResult<Scheme> {
    s.parse::<Scheme>().map_err(|e| to_py(e, None))
}

/// The Python name of a scheme.
pub(crate) fn scheme_name(s: Scheme) -> &'static str {
    match s {
        Scheme::Euler => "euler",
        Scheme::Rk4 => "rk4",
    }
}

/// An integer argument of type `T` (a count, a seed). Any Python integer is taken
/// while Python binds the arguments; one that `T` cannot hold (a negative count, a seed
/// of 2**70) is kept and refused by [`Int::get`] as a `ParameterError` naming the
/// argument, where pyo3 would raise an `OverflowError` without the name. What is not an
/// integer at all (a float, a string) stays the binding's `TypeError`.
pub(crate) struct Int<T>(Result<T, String>);

impl<T> Int<T> {
    /// A value known to fit (a default of the signature).
    pub(crate) const fn new(v: T) -> Self {
        Int(Ok(v))
    }
}

impl<'py, T: FromPyObject<'py>> FromPyObject<'py> for Int<T> {
    fn extract_bound(ob: &Bound<'py, PyAny>) -> PyResult<Self> {
        match ob.extract::<T>() {
            Ok(v) => Ok(Int(Ok(v))),
            Err(e) if e.is_instance_of::<PyOverflowError>(ob.py()) => Ok(Int(Err(ob.to_string()))),
            Err(e) => Err(e),
        }
    }
}

macro_rules! int_get {
    ($($t:ty),*) => {
        $(
            impl Int<$t> {
                /// The value, or a `ParameterError` naming `name` if it is out of range.
                pub(crate) fn get(self, name: &str) -> PyResult<$t> {
                    self.0.map_err(|v| {
                        ParameterError(format!(
                            "{name} = {v} is out of range: it is negative or above {}",
                            <$t>::MAX
                        ))
                    })
                }
            }
        )*
    };
}
int_get!(usize, u64);
