//! Arguments in (numpy arrays or sequences, checked for shape and dtype, named in the error)
//! and values out (numpy arrays, dicts through the library's own serde forms).

use crate::errors::{key_error, value_error};
use climb_robot::{Limb, LimbNames};
use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion};
use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;

/// Largest error allowed in a rotation block given as a pose matrix (|RᵀR − I|, max entry):
/// loose enough for a matrix printed with 9 digits, tight enough to catch a scaled or skewed one.
const ROTATION_TOL: f64 = 1e-6;

/// A float64 array or a sequence of numbers, with its shape (C order).
pub fn f64_array(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        let dtype = arr.dtype();
        let shape = arr.shape().to_vec();
        let Ok(typed) = obj.cast::<PyArrayDyn<f64>>() else {
            return Err(value_error(format!(
                "`{name}`: expected a float64 array, got dtype {} with shape {shape:?}",
                dtype.str().map(|s| s.to_string()).unwrap_or_default()
            )));
        };
        let ro = typed.readonly();
        let v: Vec<f64> = ro.as_array().iter().copied().collect();
        return Ok((shape, v));
    }
    // A (nested) sequence of numbers: let numpy shape it.
    let np = obj.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .and_then(|a| a.call_method1("astype", ("float64",)))
        .map_err(|_| {
            value_error(format!(
                "`{name}`: expected an array of numbers, got {}",
                short_repr(obj)
            ))
        })?;
    let typed = arr
        .cast::<PyArrayDyn<f64>>()
        .map_err(|_| value_error(format!("`{name}`: expected an array of numbers")))?;
    let shape = typed.shape().to_vec();
    let v: Vec<f64> = typed.readonly().as_array().iter().copied().collect();
    Ok((shape, v))
}

/// A vector of `len` numbers (any length when `None`).
pub fn f64_vec(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let (shape, v) = f64_array(obj, name)?;
    if shape.len() != 1 || len.is_some_and(|n| n != v.len()) {
        return Err(value_error(format!(
            "`{name}`: expected shape ({},), got {shape:?}",
            len.map(|n| n.to_string()).unwrap_or_else(|| "n".into())
        )));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(value_error(format!("`{name}`: {x} is not a finite number")));
    }
    Ok(v)
}

/// A point of three numbers.
pub fn point3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<nalgebra::Point3<f64>> {
    let v = f64_vec(obj, name, Some(3))?;
    Ok(nalgebra::Point3::new(v[0], v[1], v[2]))
}

/// A rigid pose from a 4 × 4 homogeneous matrix (rotation orthonormal, last row 0 0 0 1).
pub fn pose(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Isometry3<f64>> {
    let (shape, v) = f64_array(obj, name)?;
    if shape != [4, 4] {
        return Err(value_error(format!(
            "`{name}`: expected a 4x4 pose matrix, got shape {shape:?}"
        )));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(value_error(format!("`{name}`: not finite")));
    }
    let m = Matrix4::from_row_slice(&v);
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    let last = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
    if err > ROTATION_TOL || r.determinant() < 0.0 || last != [0.0, 0.0, 0.0, 1.0] {
        return Err(value_error(format!(
            "`{name}`: not a rigid pose (rotation block off orthonormal by {err:.1e}, or last row {last:?} is not [0, 0, 0, 1])"
        )));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rot,
    ))
}

/// A pose as its 4 × 4 homogeneous matrix.
pub fn pose_matrix(p: &Isometry3<f64>) -> Vec<f64> {
    let m = p.to_homogeneous();
    let mut out = Vec::with_capacity(16);
    for r in 0..4 {
        for c in 0..4 {
            out.push(m[(r, c)]);
        }
    }
    out
}

/// A pose as a (4, 4) float64 array.
pub fn pose_array<'py>(py: Python<'py>, p: &Isometry3<f64>) -> Bound<'py, PyArray2<f64>> {
    matrix(py, 4, 4, pose_matrix(p))
}

/// Poses as an (n, 4, 4) float64 array.
pub fn poses_array<'py>(py: Python<'py>, ps: &[Isometry3<f64>]) -> Bound<'py, PyArray3<f64>> {
    let v: Vec<f64> = ps.iter().flat_map(pose_matrix).collect();
    Array3::from_shape_vec((ps.len(), 4, 4), v)
        .expect("16 values a pose")
        .into_pyarray(py)
}

/// A (rows, cols) float64 array from row-major values.
pub fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    v: Vec<f64>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((rows, cols), v)
        .expect("rows x cols values")
        .into_pyarray(py)
}

/// A 1-D float64 array.
pub fn vector<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// A limb by a robot's name for it or by its slot's; a `KeyError` naming it otherwise.
pub fn limb_in(names: &LimbNames, name: &str) -> PyResult<Limb> {
    names.limb(name).ok_or_else(|| {
        let mut known = names.all().to_vec();
        for s in Limb::NAMES {
            if !known.iter().any(|k| k == s) {
                known.push(s.to_string());
            }
        }
        key_error(format!("unknown limb `{name}` (use {})", known.join(", ")))
    })
}

/// A serde value as a Python object (dicts, lists, numbers, strings) through JSON: the same
/// keys and values as the files the CLI writes.
pub fn to_py_value<'py, T: serde::Serialize>(
    py: Python<'py>,
    v: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| crate::errors::OutputError::new_err(format!("encoding a value: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python object (dicts, lists, numbers, strings) as JSON text.
pub fn to_json_text(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    obj.py()
        .import("json")?
        .call_method1("dumps", (obj,))
        .and_then(|s| s.extract::<String>())
        .map_err(|e| value_error(format!("`{name}`: not JSON-like data ({e})")))
}

/// `repr(obj)`, shortened for messages.
pub fn short_repr(obj: &Bound<'_, PyAny>) -> String {
    let r = obj
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into());
    climb_scene::shorten(&r)
}
