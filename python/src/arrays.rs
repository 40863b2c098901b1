//! Arguments from Python: gray frames as numpy arrays (read in place, never copied), joint
//! vectors and poses, each refused with an error that names the argument.

use crate::errors::{arg_type, arg_value};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray2,
    PyReadonlyArray3, PyUntypedArray, PyUntypedArrayMethods, dtype,
};
use pyo3::prelude::*;

/// A numpy array of `arg`, of dtype uint8, `ndim` dimensions, C-contiguous; `what` says what
/// the dimensions are (for the messages).
fn gray_array<'a, 'py>(
    arg: &str,
    obj: &'a Bound<'py, PyAny>,
    ndim: usize,
    what: &str,
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let py = obj.py();
    let arr = obj.cast::<PyUntypedArray>().map_err(|_| {
        let ty = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        arg_type(
            arg,
            format!("expected a numpy.ndarray of dtype uint8 and shape {what}, got {ty}"),
        )
    })?;
    if !arr.dtype().is_equiv_to(&dtype::<u8>(py)) {
        return Err(arg_type(
            arg,
            format!(
                "dtype {}, expected uint8 (8-bit gray levels; convert with .astype(numpy.uint8))",
                arr.dtype()
            ),
        ));
    }
    if arr.ndim() != ndim {
        return Err(arg_value(
            arg,
            format!(
                "a {}-D array of shape {:?}, expected {ndim}-D {what}",
                arr.ndim(),
                arr.shape()
            ),
        ));
    }
    if !arr.is_c_contiguous() {
        return Err(arg_value(
            arg,
            format!(
                "the array of shape {:?} is not C-contiguous (numpy.ascontiguousarray makes a contiguous copy)",
                arr.shape()
            ),
        ));
    }
    for (axis, &n) in arr.shape().iter().enumerate() {
        if u32::try_from(n).is_err() {
            return Err(arg_value(
                arg,
                format!("axis {axis} has {n} elements, more than a frame side can have"),
            ));
        }
    }
    Ok(arr)
}

/// A gray frame `(H, W)`: the borrowed numpy array (its pixels are read where they are).
pub fn frame<'py>(arg: &str, obj: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArray2<'py, u8>> {
    let arr = gray_array(arg, obj, 2, "(H, W)")?;
    let arr = arr
        .cast::<PyArray2<u8>>()
        .map_err(|e| arg_type(arg, e.to_string()))?;
    arr.try_readonly()
        .map_err(|e| arg_value(arg, format!("cannot be read: {e}")))
}

/// A stack of gray frames `(N, H, W)`.
pub fn frames<'py>(arg: &str, obj: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArray3<'py, u8>> {
    let arr = gray_array(arg, obj, 3, "(N, H, W)")?;
    let arr = arr
        .cast::<PyArray3<u8>>()
        .map_err(|e| arg_type(arg, e.to_string()))?;
    arr.try_readonly()
        .map_err(|e| arg_value(arg, format!("cannot be read: {e}")))
}

/// `(width, height)` of a frame array and its pixels, row-major.
pub fn pixels<'a>(arr: &'a PyReadonlyArray2<'_, u8>) -> PyResult<(u32, u32, &'a [u8])> {
    let shape = arr.shape();
    let px = arr
        .as_slice()
        .map_err(|e| arg_value("frame", e.to_string()))?;
    // `gray_array` checked that both sides fit in u32.
    Ok((shape[1] as u32, shape[0] as u32, px))
}

/// A vector of `n` finite numbers (a sequence or a 1-D array); `names` name its elements in
/// messages (the joints).
pub fn vector(arg: &str, obj: &Bound<'_, PyAny>, names: &[&str]) -> PyResult<Vec<f64>> {
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(arg_type(arg, "expected a sequence of numbers, got a str"));
    }
    let v: Vec<f64> = obj
        .extract()
        .map_err(|e| arg_type(arg, format!("expected a sequence of numbers ({e})")))?;
    if v.len() != names.len() {
        return Err(arg_value(
            arg,
            format!(
                "{} values, expected {} ({})",
                v.len(),
                names.len(),
                names.join(", ")
            ),
        ));
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(arg_value(
            arg,
            format!("element {i} ({}) is {x}, not a finite number", names[i]),
        ));
    }
    Ok(v)
}

/// A 4x4 homogeneous rigid transform (rotation and translation; last row 0 0 0 1).
pub fn pose(arg: &str, obj: &Bound<'_, PyAny>) -> PyResult<ibvs::nalgebra::Isometry3<f64>> {
    let rows: Vec<Vec<f64>> = obj.extract().map_err(|e| {
        arg_type(
            arg,
            format!("expected a 4x4 homogeneous transform (numpy array or nested lists): {e}"),
        )
    })?;
    if rows.len() != 4 || rows.iter().any(|r| r.len() != 4) {
        let shape: Vec<usize> = rows.iter().map(Vec::len).collect();
        return Err(arg_value(
            arg,
            format!(
                "expected a 4x4 matrix, got {} rows of lengths {shape:?}",
                rows.len()
            ),
        ));
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(arg_value(arg, "an element is not a finite number"));
    }
    let m = ibvs::nalgebra::Matrix4::from_fn(|i, j| rows[i][j]);
    let last = m.row(3);
    if (last - ibvs::nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0))
        .abs()
        .max()
        > 1e-9
    {
        return Err(arg_value(
            arg,
            format!("the last row is {last:.6}, expected 0 0 0 1"),
        ));
    }
    let r = m.fixed_view::<3, 3>(0, 0).into_owned();
    let orth = (r.transpose() * r - ibvs::nalgebra::Matrix3::identity())
        .abs()
        .max();
    if orth > 1e-6 || r.determinant() < 0.0 {
        return Err(arg_value(
            arg,
            format!(
                "the upper-left 3x3 block is not a rotation (|R^T R - I| = {orth:.2e}, det {:.6})",
                r.determinant()
            ),
        ));
    }
    let rot = ibvs::nalgebra::UnitQuaternion::from_matrix(&r);
    let t = ibvs::nalgebra::Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    Ok(ibvs::nalgebra::Isometry3::from_parts(t, rot))
}

/// A 4x4 numpy array of a rigid transform.
pub fn pose_array<'py>(
    py: Python<'py>,
    iso: &ibvs::nalgebra::Isometry3<f64>,
) -> Bound<'py, PyArray2<f64>> {
    let m = iso.to_homogeneous();
    matrix_array(
        py,
        &ibvs::nalgebra::DMatrix::from_fn(4, 4, |i, j| m[(i, j)]),
    )
}

/// A numpy array of a matrix (row-major copy).
pub fn matrix_array<'py>(
    py: Python<'py>,
    m: &ibvs::nalgebra::DMatrix<f64>,
) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect();
    PyArray2::from_vec2(py, &rows).expect("rows of equal length")
}

/// A 1-D numpy array of `v`.
pub fn vector_array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}
