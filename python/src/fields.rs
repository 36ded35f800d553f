//! Parameter structs ⇄ Python dicts, through their own serde fields: no field is typed
//! here, so a parameter added to a Rust struct is in Python at once.

use crate::errors::{DataError, ParameterError, ShapeError};
use flexrobot::{Accelerometer, Gyro};
use nalgebra::{Matrix3, Vector3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use pythonize::{depythonize, pythonize};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A dict from `key => value` pairs, written as the Python dict `{key: value, …}` it
/// makes: `py_dict!(py, { "re" => m.re, "im" => m.im })` is a `PyResult` of the dict.
macro_rules! py_dict {
    ($py:expr, { $($key:literal => $value:expr),* $(,)? }) => {
        (|| -> ::pyo3::PyResult<_> {
            let d = ::pyo3::types::PyDict::new($py);
            $(d.set_item($key, $value)?;)*
            Ok(d)
        })()
    };
}
pub(crate) use py_dict;

/// A list of one dict per item: the rows of a table, as Python reads them.
pub(crate) fn dict_list<'py, T>(
    py: Python<'py>, items: impl IntoIterator<Item = T>,
    dict: impl FnMut(T) -> PyResult<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyList>> {
    let dicts = items.into_iter().map(dict).collect::<PyResult<Vec<_>>>()?;
    PyList::new(py, dicts)
}

/// The items of the list argument `name` ("logs", "datasets", "joints") with their
/// indices, each as a dict: one that is not is a `ParameterError` ("logs[2] must be a
/// dict") when the iteration reaches it.
pub(crate) fn dict_items<'py, 'a>(
    name: &'a str, list: &Bound<'py, PyList>,
) -> impl Iterator<Item = PyResult<(usize, Bound<'py, PyDict>)>> + 'a
where
    'py: 'a,
{
    list.iter().enumerate().map(move |(i, item)| {
        item.downcast_into::<PyDict>()
            .map(|d| (i, d))
            .map_err(|_| ParameterError(format!("{name}[{i}] must be a dict")))
    })
}

/// The items of the sequence argument `name` (a list, a tuple, a NumPy array, …): a
/// string, a dict or anything that cannot be iterated is a `ParameterError` naming it.
pub(crate) fn sequence_items<'py>(
    name: &str, obj: &Bound<'py, PyAny>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let refused = || {
        ParameterError(format!(
            "{name} must be a sequence (a list or a tuple), got {}",
            obj.get_type()
                .name()
                .map_or_else(|_| "?".to_string(), |n| n.to_string())
        ))
    };
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyDict>() {
        return Err(refused());
    }
    // any iterable: a NumPy array is no `collections.abc.Sequence`
    obj.try_iter().map_err(|_| refused())?.collect()
}

/// The entry `key` of `d`, the `i`-th `what` ("log", "data set") of a list: a missing
/// one is a `DataError` ("log 2 has no \"u\"").
pub(crate) fn required_item<'py>(
    d: &Bound<'py, PyDict>, what: &str, i: usize, key: &str,
) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| DataError(format!("{what} {i} has no {key:?}")))
}

/// A parameter struct as a dict of its fields.
pub(crate) fn to_dict<'py, T: Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyDict>> {
    let obj = pythonize(py, v).map_err(|e| ParameterError(e.to_string()))?;
    obj.downcast_into::<PyDict>()
        .map_err(|_| ParameterError("parameters are not a struct"))
}

/// `base` with the entries of `d` over it: a key that is not one of the struct's fields,
/// or a value of the wrong type, is a `ParameterError` naming it (`what` says which
/// parameters: "joint 1", "arm", …). NumPy arrays and scalars are taken as the lists and
/// numbers they hold.
pub(crate) fn updated<T: Serialize + DeserializeOwned>(
    what: &str, d: &Bound<'_, PyDict>, base: &T,
) -> PyResult<T> {
    let full = to_dict(d.py(), base)?;
    for (k, v) in d.iter() {
        if !full.contains(&k)? {
            let k: String = k.extract().unwrap_or_else(|_| format!("{k}"));
            let known: Vec<String> = full.keys().iter().map(|k| k.to_string()).collect();
            return Err(ParameterError(format!(
                "unknown {what} parameter {k:?}; known: {}",
                known.join(", ")
            )));
        }
        full.set_item(k, plain(&v)?)?;
    }
    depythonize::<T>(full.as_any()).map_err(|e| {
        // the whole struct failed: name the first entry of `d` that fails alone
        let culprit = d.iter().find_map(|(k, v)| {
            let one = to_dict(d.py(), base).ok()?;
            one.set_item(&k, plain(&v).ok()?).ok()?;
            depythonize::<T>(one.as_any()).err().map(|e| (k, v, e))
        });
        match culprit {
            Some((k, v, e)) => ParameterError(format!(
                "{what} parameter {k} = {}: {e}",
                v.repr().map_or_else(|_| "?".to_string(), |r| r.to_string())
            )),
            None => ParameterError(format!("{what} parameters: {e}")),
        }
    })
}

/// A NumPy array or scalar as the Python list or number it holds (`.tolist()`); any
/// other value as it is.
fn plain<'py>(v: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let numpy = v
        .get_type()
        .module()
        .is_ok_and(|m| m.to_str().is_ok_and(|m| m == "numpy"));
    if numpy && v.hasattr("tolist")? {
        v.call_method0("tolist")
    } else {
        Ok(v.clone())
    }
}

/// A dict's key `key` as 3 numbers, or `base`.
fn vec3(d: &Bound<'_, PyDict>, key: &str, base: Vector3<f64>) -> PyResult<Vector3<f64>> {
    match d.get_item(key)? {
        None => Ok(base),
        Some(v) => {
            let v: Vec<f64> = v
                .extract()
                .map_err(|_| ParameterError(format!("{key} must be 3 numbers")))?;
            if v.len() != 3 {
                return Err(ShapeError(format!(
                    "{key} has length {}, expected 3",
                    v.len()
                )));
            }
            Ok(Vector3::new(v[0], v[1], v[2]))
        }
    }
}

const ACCELEROMETER_KEYS: [&str; 5] = ["rotation", "offset", "bias", "axes", "noise_std"];
const GYRO_KEYS: [&str; 4] = ["rotation", "bias", "axes", "noise_std"];

/// What an accelerometer and a gyro have alike: (rotation, bias, axes, noise_std).
type Mounting = (Matrix3<f64>, Vector3<f64>, Vec<usize>, f64);

/// The mounting entries of `d` over `base`, after checking `d` has only `keys`.
fn mounting_updated(
    sensor: &str, keys: &[&str], d: &Bound<'_, PyDict>, base: Mounting,
) -> PyResult<Mounting> {
    for k in d.keys() {
        let k: String = k.extract()?;
        if !keys.contains(&k.as_str()) {
            return Err(ParameterError(format!(
                "unknown {sensor} parameter {k:?}; known: {}",
                keys.join(", ")
            )));
        }
    }
    let rotation = match d.get_item("rotation")? {
        None => base.0,
        Some(v) => {
            let rows: Vec<Vec<f64>> = v
                .extract()
                .map_err(|_| ParameterError("rotation must be a 3×3 matrix (rows)"))?;
            if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
                return Err(ShapeError("rotation must have shape (3, 3)"));
            }
            Matrix3::from_fn(|i, j| rows[i][j])
        }
    };
    let axes = match d.get_item("axes")? {
        None => base.2,
        Some(v) => v
            .extract()
            .map_err(|_| ParameterError("axes must be a list of 0, 1, 2"))?,
    };
    let noise_std = match d.get_item("noise_std")? {
        None => base.3,
        Some(v) => v
            .extract()
            .map_err(|_| ParameterError("noise_std must be a number"))?,
    };
    Ok((rotation, vec3(d, "bias", base.1)?, axes, noise_std))
}

/// The accelerometer with the entries of `d` over `base` (its rotation as 3 rows).
pub(crate) fn accelerometer_updated(
    d: &Bound<'_, PyDict>, base: &Accelerometer,
) -> PyResult<Accelerometer> {
    let b = (base.rotation, base.bias, base.axes.clone(), base.noise_std);
    let (rotation, bias, axes, noise_std) =
        mounting_updated("accelerometer", &ACCELEROMETER_KEYS, d, b)?;
    let offset = vec3(d, "offset", base.offset)?;
    Ok(Accelerometer {
        rotation,
        offset,
        bias,
        axes,
        noise_std,
    })
}

/// The gyro with the entries of `d` over `base` (its rotation as 3 rows).
pub(crate) fn gyro_updated(d: &Bound<'_, PyDict>, base: &Gyro) -> PyResult<Gyro> {
    let b = (base.rotation, base.bias, base.axes.clone(), base.noise_std);
    let (rotation, bias, axes, noise_std) = mounting_updated("gyro", &GYRO_KEYS, d, b)?;
    Ok(Gyro {
        rotation,
        bias,
        axes,
        noise_std,
    })
}

/// A sensor's mounting as a dict (its rotation as 3 rows).
fn mounting_dict<'py>(
    py: Python<'py>, rotation: &Matrix3<f64>, bias: &Vector3<f64>, axes: &[usize], noise_std: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| rotation[(i, j)]).collect())
        .collect();
    d.set_item("rotation", rows)?;
    d.set_item("bias", bias.as_slice().to_vec())?;
    d.set_item("axes", axes.to_vec())?;
    d.set_item("noise_std", noise_std)?;
    Ok(d)
}

/// The gyro as a dict (its rotation as 3 rows).
pub(crate) fn gyro_dict<'py>(py: Python<'py>, g: &Gyro) -> PyResult<Bound<'py, PyDict>> {
    mounting_dict(py, &g.rotation, &g.bias, &g.axes, g.noise_std)
}

/// The accelerometer as a dict (its rotation as 3 rows).
pub(crate) fn accelerometer_dict<'py>(
    py: Python<'py>, a: &Accelerometer,
) -> PyResult<Bound<'py, PyDict>> {
    let d = mounting_dict(py, &a.rotation, &a.bias, &a.axes, a.noise_std)?;
    d.set_item("offset", a.offset.as_slice().to_vec())?;
    Ok(d)
}
