//! numpy arrays and integers in and out. Inputs are any real array-like (numpy array of a
//! bool, integer or float dtype, list, tuple, scalar where one value is wanted), converted to
//! f64; `None`, complex, string and object input is a `TypeError` naming the argument (numpy
//! would turn `None` into NaN and drop an imaginary part silently); a wrong number of
//! dimensions or a wrong length is a `ShapeError` naming the argument and both shapes.
//! Integer arguments are checked by [`count`] into a `ConfigError` naming the argument, not a
//! built-in `OverflowError`.

use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt};

use crate::errors;

/// Checks an integer argument `what` against `lo..=hi`: a `ConfigError` naming it otherwise.
///
/// Integer arguments are declared `i128` so that a negative or too large one reaches this
/// check (as `u64` or `usize`, pyo3 would raise the built-in `OverflowError`); only an int
/// beyond ±2¹²⁷ still does.
pub fn count(v: i128, lo: u64, hi: u64, what: &str) -> PyResult<u64> {
    match u64::try_from(v) {
        Ok(x) if (lo..=hi).contains(&x) => Ok(x),
        _ => Err(errors::config(format!(
            "{what} must be between {lo} and {hi}, got {v}"
        ))),
    }
}

/// [`count`] as a `usize`.
pub fn size(v: i128, lo: usize, hi: usize, what: &str) -> PyResult<usize> {
    // usize is at most 64 bits on every target the package builds for.
    count(v, lo as u64, hi as u64, what).map(|x| x as usize)
}

/// A seed: any integer in `0..=2⁶⁴ − 1`.
pub fn seed(v: i128, what: &str) -> PyResult<u64> {
    count(v, 0, u64::MAX, what)
}

/// A Python float or int as f64 (`None` for anything else, e.g. a sequence).
pub fn scalar(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(None);
    }
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return obj.extract::<f64>().map(Some);
    }
    Ok(None)
}

/// `obj` as a float64 array of any shape, refusing what is not real numbers (see the module
/// docs).
fn real<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    if obj.is_none() {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected an array of real numbers, got None"
        )));
    }
    let a = obj.py().import("numpy")?.call_method1("asarray", (obj,))?;
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        let dtype = a.getattr("dtype")?.str()?.to_string();
        return Err(PyTypeError::new_err(format!(
            "{what}: expected an array of real numbers, got dtype {dtype}"
        )));
    }
    a.extract()
}

/// Reads `what` as `n` numbers: shape `(n,)` (or a scalar when `n == 1`).
pub fn vector(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let a = real(obj, what)?;
    let shape = a.shape().to_vec();
    let ok = match shape.len() {
        0 => n == 1,
        1 => shape[0] == n,
        _ => false,
    };
    if !ok {
        return Err(errors::shape(format!(
            "{what}: expected shape ({n},), got {}",
            shape_text(&shape)
        )));
    }
    Ok(a.as_array().iter().copied().collect())
}

/// A shape as Python writes it: `()`, `(3,)`, `(2, 3)`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Reads `what` as any number of values of shape `(k,)` (a scalar is one value).
pub fn any_vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let a = real(obj, what)?;
    if a.ndim() > 1 {
        return Err(errors::shape(format!(
            "{what}: expected a 1-D array, got shape {}",
            shape_text(a.shape())
        )));
    }
    Ok(a.as_array().iter().copied().collect())
}

/// Reads `what` as `(N, cols)` values (or `(N,)`, one column) where `rows` gives N: returns
/// the number of columns and the values row-major.
pub fn rows(obj: &Bound<'_, PyAny>, rows: usize, what: &str) -> PyResult<(usize, Vec<f64>)> {
    let a = real(obj, what)?;
    let shape = a.shape().to_vec();
    let cols = match shape.as_slice() {
        [m] if *m == rows => 1,
        [m, d] if *m == rows => *d,
        _ => {
            return Err(errors::shape(format!(
                "{what}: expected shape ({rows}, dof) or ({rows},) to match t, got {}",
                shape_text(&shape)
            )))
        }
    };
    Ok((cols, a.as_array().iter().copied().collect()))
}

/// A state argument: one state `(n,)` (`Single`) or a batch `(k, n)` (`Batch`, row-major).
pub enum States {
    /// One state.
    Single(Vec<f64>),
    /// `k` states of `n` values each, row-major (`k` may be 0).
    Batch(usize, Vec<f64>),
}

/// Reads `what` as one state of `n` values or a batch of shape `(k, n)`.
pub fn states(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<States> {
    let a = real(obj, what)?;
    let shape = a.shape().to_vec();
    match shape.len() {
        2 if shape[1] == n => Ok(States::Batch(
            shape[0],
            a.as_array().iter().copied().collect(),
        )),
        0 | 1 => vector(a.as_any(), n, what).map(States::Single),
        _ => Err(errors::shape(format!(
            "{what}: expected shape ({n},) or (k, {n}), got {}",
            shape_text(&shape)
        ))),
    }
}

/// A 1-D float64 array.
pub fn out1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_pyarray(py)
}

/// A 2-D float64 array of shape `(rows, cols)` (`v` row-major, of `rows * cols` values; no
/// rows keeps the columns: shape `(0, cols)`).
pub fn out2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    v: Vec<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = Array2::from_shape_vec((rows, cols), v)
        .map_err(|e| errors::shape(format!("internal array shape: {e}")))?;
    Ok(a.into_pyarray(py))
}
