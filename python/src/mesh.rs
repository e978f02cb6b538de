//! `mirrorbake.Mesh` and `load_mesh`: a validated triangle mesh (mirrorbake_core::mesh::Mesh)
//! from numpy arrays, trimesh or a file, and its arrays back as read-only numpy views.

use crate::arrays::{floats, indices, view};
use crate::errors;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyTuple, PyType};
use std::path::PathBuf;

/// A triangle mesh: positions, one unit normal per vertex, triangles.
///
/// Conventions (the project's SPEC): right-handed world, +Y up, any unit of length; the mesh
/// is used as given (no re-centering or re-scaling). Normals are the given ones (normalised),
/// else smooth area-weighted ones. Zero-area triangles are dropped (``degenerate_dropped``).
///
/// ``vertices``: (N, 3) float32 or float64 (float16 and integer arrays raise TypeError);
/// ``faces``: (M, 3) integer indices into ``vertices``, counter-clockwise seen from the side
/// the face normal points to; ``normals``: None or (N, 3) float. Converted once to float32 and
/// uint32. ValueError for a wrong shape, a non-finite coordinate, an index out of range, or
/// no triangles; the message names the element.
#[pyclass(frozen, module = "mirrorbake", name = "Mesh")]
pub struct PyMesh {
    pub mesh: Mesh,
}

impl PyMesh {
    pub fn build(name: &str, vertices: &Bound<'_, PyAny>, faces: &Bound<'_, PyAny>, normals: Option<&Bound<'_, PyAny>>) -> PyResult<PyMesh> {
        let (_, p) = floats(vertices, "vertices", 2, 3, "(N, 3)")?;
        let positions: Vec<Vec3> = p.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        let triangles = indices(faces, "faces")?;
        let normals = match normals {
            Some(n) if !n.is_none() => {
                let (_, n) = floats(n, "normals", 2, 3, "(N, 3)")?;
                Some(n.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
            }
            _ => None,
        };
        let mesh = Mesh::new(name, positions, normals, triangles).map_err(errors::value)?;
        Ok(PyMesh { mesh })
    }
}

#[pymethods]
impl PyMesh {
    #[new]
    #[pyo3(signature = (vertices, faces, normals = None, name = "array"))]
    fn new(vertices: &Bound<'_, PyAny>, faces: &Bound<'_, PyAny>, normals: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<PyMesh> {
        PyMesh::build(name, vertices, faces, normals)
    }

    /// A mesh from a ``trimesh.Trimesh``: its vertices and faces, and its vertex normals when
    /// it has them already (read from the file or set), else mirrorbake's area-weighted ones
    /// (trimesh would compute its own, angle-weighted).
    #[classmethod]
    #[pyo3(signature = (mesh, name = None))]
    fn from_trimesh(_cls: &Bound<'_, PyType>, mesh: &Bound<'_, PyAny>, name: Option<&str>) -> PyResult<PyMesh> {
        let vertices = mesh.getattr("vertices")?;
        let faces = mesh.getattr("faces")?;
        // trimesh keeps given or loaded normals in its cache; reading `vertex_normals` would
        // compute (and cache) its own.
        let cached = mesh.getattr("_cache").and_then(|c| c.call_method1("__contains__", ("vertex_normals",))).and_then(|b| b.extract::<bool>()).unwrap_or(false);
        let normals = if cached { Some(mesh.getattr("vertex_normals")?) } else { None };
        let default_name = mesh.getattr("metadata").ok().and_then(|m| m.get_item("file_name").ok()).and_then(|n| n.extract::<String>().ok()).unwrap_or_else(|| "trimesh".to_string());
        PyMesh::build(name.unwrap_or(&default_name), &vertices, &faces, normals.as_ref())
    }

    /// Positions, (N, 3) float32, read-only.
    #[getter]
    fn vertices<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let m = &slf.get().mesh;
        let data: &[f32] = bytemuck::cast_slice(m.positions());
        // SAFETY: the mesh lives in this frozen object and never changes.
        unsafe { view(data, (m.vertex_count(), 3), slf.clone().into_any()) }
    }

    /// Unit vertex normals, (N, 3) float32, read-only.
    #[getter]
    fn normals<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let m = &slf.get().mesh;
        let data: &[f32] = bytemuck::cast_slice(m.normals());
        // SAFETY: as `vertices`.
        unsafe { view(data, (m.vertex_count(), 3), slf.clone().into_any()) }
    }

    /// Triangles, (M, 3) uint32 vertex indices, read-only (degenerate ones dropped).
    #[getter]
    fn faces<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let m = &slf.get().mesh;
        let data: &[u32] = bytemuck::cast_slice(m.triangles());
        // SAFETY: as `vertices`.
        unsafe { view(data, (m.triangle_count(), 3), slf.clone().into_any()) }
    }

    #[getter]
    fn vertex_count(&self) -> usize {
        self.mesh.vertex_count()
    }
    #[getter]
    fn triangle_count(&self) -> usize {
        self.mesh.triangle_count()
    }
    /// Zero-area triangles dropped when the mesh was built.
    #[getter]
    fn degenerate_dropped(&self) -> usize {
        self.mesh.degenerate_dropped()
    }
    /// The file, built-in or name the mesh came from (used in messages).
    #[getter]
    fn name(&self) -> &str {
        self.mesh.source()
    }
    /// 64-bit fingerprint of the geometry: a table is only used with the mesh it was baked from.
    #[getter]
    fn fingerprint(&self) -> u64 {
        self.mesh.fingerprint()
    }
    /// Axis-aligned bounds ((min x, y, z), (max x, y, z)).
    #[getter]
    fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let (lo, hi) = self.mesh.bounds();
        (lo.to_array(), hi.to_array())
    }

    fn __len__(&self) -> usize {
        self.mesh.vertex_count()
    }

    fn __repr__(&self) -> String {
        format!("Mesh({:?}: {} vertices, {} triangles)", self.mesh.source(), self.mesh.vertex_count(), self.mesh.triangle_count())
    }

    /// Pickles as its arrays (float32 and normals unit already: rebuilt bit for bit, same
    /// fingerprint), so meshes travel to Dask or multiprocessing workers.
    fn __reduce__<'py>(slf: Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let cls = py.get_type::<PyMesh>().into_any();
        let v = Self::vertices(slf.clone())?.call_method0("copy")?;
        let f = Self::faces(slf.clone())?.call_method0("copy")?;
        let n = Self::normals(slf.clone())?.call_method0("copy")?;
        let args = PyTuple::new(py, [v, f, n, slf.get().mesh.source().into_pyobject(py)?.into_any()])?;
        Ok((cls, args))
    }
}

/// Loads a mesh: a file (.obj, .ply, .stl, .gltf, .glb; all parts merged into one mesh, the
/// file's normals where it has them) or a built-in name (teapot, sphere, mirrors, corner).
/// FileNotFoundError for a missing file, ValueError for a malformed one.
#[pyfunction]
pub fn load_mesh(path: PathBuf) -> PyResult<PyMesh> {
    let spec = path.to_str().ok_or_else(|| errors::value(format!("{}: the path is not UTF-8", path.display())))?;
    let mesh = mirrorbake_assets::load_mesh(spec).map_err(errors::asset)?;
    Ok(PyMesh { mesh })
}
