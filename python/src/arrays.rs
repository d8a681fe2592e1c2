//! numpy arrays in and out. Inputs are any array-like (numpy array of any real dtype, list,
//! tuple, scalar where one value is wanted), converted to f64; a wrong number of dimensions or
//! a wrong length is a `ShapeError` naming the argument and both shapes.

use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::errors;

/// A Python float or int as f64 (`None` for anything else, e.g. a sequence).
pub fn scalar(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    use pyo3::types::{PyFloat, PyInt};
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return obj.extract::<f64>().map(Some);
    }
    Ok(None)
}

/// Reads `what` as `n` numbers: shape `(n,)` (or a scalar when `n == 1`).
pub fn vector(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract()?;
    let shape = a.shape().to_vec();
    let ok = match shape.len() {
        0 => n == 1,
        1 => shape[0] == n,
        _ => false,
    };
    if !ok {
        return Err(errors::shape(format!(
            "{what}: expected shape ({n},), got {shape:?}"
        )));
    }
    Ok(a.as_array().iter().copied().collect())
}

/// Reads `what` as any number of values of shape `(k,)` (a scalar is one value).
pub fn any_vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract()?;
    if a.ndim() > 1 {
        return Err(errors::shape(format!(
            "{what}: expected a 1-D array, got shape {:?}",
            a.shape()
        )));
    }
    Ok(a.as_array().iter().copied().collect())
}

/// A state argument: one state `(n,)` (`Single`) or a batch `(k, n)` (`Batch`, row-major).
pub enum States {
    /// One state.
    Single(Vec<f64>),
    /// `k` states of `n` values each, row-major.
    Batch(usize, Vec<f64>),
}

/// Reads `what` as one state of `n` values or a batch of shape `(k, n)`.
pub fn states(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<States> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract()?;
    let shape = a.shape().to_vec();
    match shape.len() {
        2 if shape[1] == n => Ok(States::Batch(
            shape[0],
            a.as_array().iter().copied().collect(),
        )),
        0 | 1 => vector(obj, n, what).map(States::Single),
        _ => Err(errors::shape(format!(
            "{what}: expected shape ({n},) or (k, {n}), got {shape:?}"
        ))),
    }
}

/// A 1-D float64 array.
pub fn out1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_pyarray(py)
}

/// A 2-D float64 array of `rows` rows (`v` row-major, `v.len()` a multiple of `rows`).
pub fn out2<'py>(py: Python<'py>, rows: usize, v: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let cols = v.len().checked_div(rows).unwrap_or(0);
    let a = Array2::from_shape_vec((rows, cols), v)
        .map_err(|e| errors::shape(format!("internal array shape: {e}")))?;
    Ok(a.into_pyarray(py))
}
