//! numpy in and out. In: any ndarray of the right kind, or a list-like numpy can convert,
//! converted once to what the Rust crates hold (f32, u32). Out: read-only views of the Rust
//! data where it lives in a frozen object, fresh arrays otherwise.
//!
//! Accepted element types (the package README, "Arrays", says why):
//! - coordinates (vertices, normals, images, environment maps): float32, float64 or longdouble
//!   arrays; float16 and integer/bool arrays raise `TypeError` (float16: 3 significant digits
//!   are not a mesh; an int vertex array is most often the faces passed as vertices). Plain
//!   lists/tuples are converted as float64 first, so `[[0, 0, 0], [1, 0, 0], [0, 1, 0]]` works.
//! - indices (faces): any integer array; float and bool arrays raise `TypeError`; negative
//!   indices `ValueError`.

use crate::errors::value;
use numpy::ndarray::{ArrayView, Dimension, IntoDimension};
use numpy::{Element, PyArray, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyAnyMethods;

/// `obj` as an ndarray: itself, or `numpy.asarray(obj, dtype)` for list-likes (`dtype` None:
/// numpy's choice, so that a list of floats given as indices stays float and is refused rather
/// than truncated).
fn as_ndarray<'py>(obj: &Bound<'py, PyAny>, what: &str, list_dtype: Option<&str>) -> PyResult<Bound<'py, PyUntypedArray>> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        return Ok(a.clone());
    }
    let np = obj.py().import("numpy")?;
    let kwargs = pyo3::types::PyDict::new(obj.py());
    if let Some(d) = list_dtype {
        kwargs.set_item("dtype", d)?;
    }
    let arr = np.call_method("asarray", (obj,), Some(&kwargs)).map_err(|e| {
        let ty = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        if e.is_instance_of::<pyo3::exceptions::PyValueError>(obj.py()) || e.is_instance_of::<PyTypeError>(obj.py()) {
            PyTypeError::new_err(format!("{what}: cannot convert a {ty} to a numpy array{}: {}", list_dtype.map(|d| format!(" of {d}")).unwrap_or_default(), e.value(obj.py())))
        } else {
            e
        }
    })?;
    Ok(arr.cast_into::<PyUntypedArray>()?)
}

fn dtype_name(a: &Bound<'_, PyUntypedArray>) -> String {
    a.dtype().str().map(|s| s.to_string()).unwrap_or_else(|_| "?".into())
}

/// Checks the shape: `(N, cols)` (or `(H, W, cols)` for `rank` 3; an empty array counts as
/// `(0, cols)`), returning it.
fn check_shape(a: &Bound<'_, PyUntypedArray>, what: &str, rank: usize, cols: usize, shape_text: &str) -> PyResult<Vec<usize>> {
    let shape = a.shape().to_vec();
    if a.len() == 0 && rank == 2 {
        return Ok(vec![0, cols]);
    }
    if shape.len() != rank || shape[rank - 1] != cols {
        return Err(value(format!("{what} must have shape {shape_text}, got {shape:?}")));
    }
    Ok(shape)
}

/// A float array of shape `shape_text` as f32, row-major.
pub fn floats(obj: &Bound<'_, PyAny>, what: &str, rank: usize, cols: usize, shape_text: &str) -> PyResult<(Vec<usize>, Vec<f32>)> {
    let a = as_ndarray(obj, what, Some("float64"))?;
    if a.len() == 0 && rank == 2 {
        return Ok((check_shape(&a, what, rank, cols, shape_text)?, vec![]));
    }
    let d = a.dtype();
    match (d.kind(), d.itemsize()) {
        (b'f', 2) => {
            return Err(PyTypeError::new_err(format!(
                "{what}: float16 arrays are refused (3 significant digits: mirror paths bounce off positions and normals at 1e-4 of the mesh's size); use float32 or float64, e.g. .astype(numpy.float32)"
            )))
        }
        (b'f', _) => {}
        (b'i' | b'u' | b'b', _) => {
            let hint = if what == "vertices" { "; did you pass the faces as vertices?" } else { "" };
            return Err(PyTypeError::new_err(format!("{what} must be a float array (float32 or float64), got {}{hint}", dtype_name(&a))));
        }
        _ => return Err(PyTypeError::new_err(format!("{what} must be a float array (float32 or float64), got {}", dtype_name(&a)))),
    }
    let shape = check_shape(&a, what, rank, cols, shape_text)?;
    if a.len() == 0 {
        return Ok((shape, vec![]));
    }
    // Convert once: float64/longdouble → float32 (round to nearest), any layout → C order
    let f32s = a.call_method1("astype", ("float32",))?;
    let arr = f32s.cast::<PyArray<f32, numpy::ndarray::IxDyn>>()?;
    let ro = arr.readonly();
    Ok((shape, ro.as_array().iter().copied().collect()))
}

/// An integer index array of shape (M, 3) as u32 triples.
pub fn indices(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[u32; 3]>> {
    let a = as_ndarray(obj, what, None)?;
    if a.len() == 0 {
        check_shape(&a, what, 2, 3, "(M, 3)")?;
        return Ok(vec![]);
    }
    match a.dtype().kind() {
        b'i' | b'u' => {}
        _ => return Err(PyTypeError::new_err(format!("{what} must be an integer array (vertex indices), got {}", dtype_name(&a)))),
    }
    check_shape(&a, what, 2, 3, "(M, 3)")?;
    if a.len() == 0 {
        return Ok(vec![]);
    }
    let i64s = a.call_method1("astype", ("int64",))?;
    let arr = i64s.cast::<PyArray<i64, numpy::ndarray::IxDyn>>()?;
    let ro = arr.readonly();
    let view = ro.as_array();
    let flat: Vec<i64> = view.iter().copied().collect();
    let mut out = Vec::with_capacity(flat.len() / 3);
    for (t, tri) in flat.chunks_exact(3).enumerate() {
        let mut v = [0u32; 3];
        for (c, &i) in tri.iter().enumerate() {
            if i < 0 || i > u32::MAX as i64 {
                return Err(value(format!("{what}: triangle {t} refers to vertex {i}, which is not a vertex index")));
            }
            v[c] = i as u32;
        }
        out.push(v);
    }
    Ok(out)
}

/// A read-only numpy view of `data` (row-major, `shape`), kept alive by `owner`.
///
/// # Safety
/// `data` must live inside `owner` and never move or change while `owner` lives (a field of a
/// frozen pyclass).
pub unsafe fn view<'py, T: Element, D: Dimension>(data: &[T], shape: impl IntoDimension<Dim = D>, owner: Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray<T, D>>> {
    let v = ArrayView::from_shape(shape, data).map_err(|e| value(format!("internal: view shape: {e}")))?;
    let arr = unsafe { PyArray::borrow_from_array(&v, owner) };
    // Read-only: the data belongs to an immutable Rust object (setflags(write=False)).
    arr.call_method1("setflags", (false,))?;
    Ok(arr)
}
