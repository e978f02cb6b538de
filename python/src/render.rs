//! `Camera`, `EnvMap`, `load_env`, `render`, `compare` and images: the CPU renderer of
//! mirrorbake-render on numpy arrays, the GIL released while it runs.

use crate::arrays::{floats, view};
use crate::errors;
use crate::mesh::PyMesh;
use crate::table::PyTable;
use mirrorbake_core::camera::Camera;
use mirrorbake_core::env::EnvMap;
use mirrorbake_core::glam::Vec3;
use mirrorbake_core::image::RgbImage;
use mirrorbake_core::mode::Mode;
use mirrorbake_core::view::View;
use mirrorbake_render::Scene;
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};
use std::path::PathBuf;

/// A pinhole camera (SPEC "Camera"): at ``origin`` looking at ``target``, ``up`` giving the
/// image's up, ``fov`` the vertical field of view in degrees. World units, +Y up; looking from
/// +Z at the origin with up +Y, world +X is on the right of the image. ValueError when the
/// origin equals the target, up is parallel to the view, or fov is not in (0, 180).
#[pyclass(frozen, module = "mirrorbake", name = "Camera")]
#[derive(Clone)]
pub struct PyCamera {
    pub camera: Camera,
}

fn vec3(v: [f32; 3]) -> Vec3 {
    Vec3::from_array(v)
}

#[pymethods]
impl PyCamera {
    #[new]
    #[pyo3(signature = (origin, target = (0.0, 0.0, 0.0), up = (0.0, 1.0, 0.0), fov = 35.0), text_signature = "(origin, target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=35.0)")]
    fn new(origin: [f32; 3], target: (f32, f32, f32), up: (f32, f32, f32), fov: f32) -> PyResult<PyCamera> {
        let camera = Camera { origin: vec3(origin), target: Vec3::new(target.0, target.1, target.2), up: Vec3::new(up.0, up.1, up.2), fov_y_deg: fov };
        camera.try_build(1, 1).map_err(errors::value)?;
        Ok(PyCamera { camera })
    }

    /// The CLI's automatic framing: looks at the bounding-box centre from front-right-above
    /// (+X, +Y, +Z), the bounding sphere filling about 80 % of the vertical field of view.
    #[classmethod]
    #[pyo3(signature = (mesh, fov = 35.0))]
    fn auto(_cls: &Bound<'_, PyType>, mesh: &Bound<'_, PyMesh>, fov: f32) -> PyResult<PyCamera> {
        let camera = mirrorbake_render::auto_camera(&mesh.get().mesh, fov);
        camera.try_build(1, 1).map_err(errors::value)?;
        Ok(PyCamera { camera })
    }

    #[getter]
    fn origin(&self) -> (f32, f32, f32) {
        self.camera.origin.into()
    }
    #[getter]
    fn target(&self) -> (f32, f32, f32) {
        self.camera.target.into()
    }
    #[getter]
    fn up(&self) -> (f32, f32, f32) {
        self.camera.up.into()
    }
    /// Vertical field of view, degrees.
    #[getter]
    fn fov(&self) -> f32 {
        self.camera.fov_y_deg
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyCamera>().is_ok_and(|o| o.get().camera == self.camera)
    }

    fn __repr__(&self) -> String {
        let c = &self.camera;
        format!("Camera(origin={:?}, target={:?}, up={:?}, fov={})", c.origin.to_array(), c.target.to_array(), c.up.to_array(), c.fov_y_deg)
    }

    fn __reduce__<'py>(slf: Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let c = slf.get().camera;
        let args = (c.origin.to_array(), <(f32, f32, f32)>::from(c.target), <(f32, f32, f32)>::from(c.up), c.fov_y_deg).into_pyobject(py)?;
        Ok((py.get_type::<PyCamera>().into_any(), args))
    }
}

/// An equirectangular environment map (SPEC "Environment map"), linear RGB, width = 2 ×
/// height: a direction d = (x, y, z) toward the environment reads u = fract(atan2(x, −z) / 2π),
/// v = acos(y) / π, (0, 0) the top-left; the top row is +Y, the centre +Z, u = 0.25 is +X.
/// From an (H, 2H, 3) float array (float16 and integer arrays raise TypeError).
#[pyclass(frozen, module = "mirrorbake", name = "EnvMap")]
pub struct PyEnvMap {
    pub env: EnvMap,
    pub name: String,
}

#[pymethods]
impl PyEnvMap {
    #[new]
    #[pyo3(signature = (pixels, name = "array"))]
    fn new(pixels: &Bound<'_, PyAny>, name: &str) -> PyResult<PyEnvMap> {
        let (shape, data) = floats(pixels, "pixels", 3, 3, "(H, 2H, 3)")?;
        let texels = data.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        let env = EnvMap::new(name, shape[1], shape[0], texels).map_err(errors::value)?;
        Ok(PyEnvMap { env, name: name.to_string() })
    }

    /// The texels, (H, W, 3) float32 linear RGB, read-only; row 0 is the top (+Y).
    #[getter]
    fn pixels<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let e = &slf.get().env;
        let data: &[f32] = bytemuck::cast_slice(e.texels());
        // SAFETY: the map lives in this frozen object and never changes.
        unsafe { view(data, (e.height(), e.width(), 3), slf.clone().into_any()) }
    }
    #[getter]
    fn width(&self) -> usize {
        self.env.width()
    }
    #[getter]
    fn height(&self) -> usize {
        self.env.height()
    }
    /// The file, built-in or name it came from.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }
    /// Linear radiance toward each unit direction of ``directions`` (…, 3), bilinear.
    fn radiance<'py>(&self, py: Python<'py>, directions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let np = py.import("numpy")?;
        let d = np.call_method1("asarray", (directions, "float32"))?;
        let shape: Vec<usize> = d.getattr("shape")?.extract()?;
        if shape.last() != Some(&3) {
            return Err(errors::value(format!("directions must have shape (..., 3), got {shape:?}")));
        }
        let (_, flat) = floats(&d.call_method1("reshape", ((-1isize, 3usize),))?, "directions", 2, 3, "(N, 3)")?;
        let out: Vec<f32> = py.detach(|| flat.chunks_exact(3).flat_map(|c| self.env.radiance(Vec3::new(c[0], c[1], c[2]).normalize_or_zero()).to_array()).collect());
        PyArray1::from_vec(py, out).call_method1("reshape", (PyTuple::new(py, shape)?,))
    }

    fn __repr__(&self) -> String {
        format!("EnvMap({:?}: {}×{})", self.name, self.env.width(), self.env.height())
    }

    fn __reduce__<'py>(slf: Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let px = Self::pixels(slf.clone())?.call_method0("copy")?;
        let args = (px, slf.get().name.clone()).into_pyobject(py)?;
        Ok((py.get_type::<PyEnvMap>().into_any(), args))
    }
}

/// Loads an environment map: a file (.exr, .hdr as stored; .png, .jpg decoded from sRGB;
/// equirectangular 2:1) or a built-in name (city, studio).
#[pyfunction]
pub fn load_env(path: PathBuf) -> PyResult<PyEnvMap> {
    let spec = path.to_str().ok_or_else(|| errors::value(format!("{}: the path is not UTF-8", path.display())))?;
    let env = mirrorbake_assets::load_env(spec).map_err(errors::asset)?;
    Ok(PyEnvMap { env, name: spec.to_string() })
}

/// `env` as a map: an EnvMap, a numpy array, or a file / built-in name.
fn env_of(env: &Bound<'_, PyAny>) -> PyResult<EnvMap> {
    if let Ok(e) = env.cast::<PyEnvMap>() {
        return Ok(e.get().env.clone());
    }
    if env.is_instance_of::<pyo3::types::PyString>() || env.hasattr("__fspath__")? {
        return Ok(load_env(env.extract()?)?.env);
    }
    Ok(PyEnvMap::new(env, "array")?.env)
}

/// An image (H, W, 3) as an RgbImage.
fn image_of(img: &Bound<'_, PyAny>, what: &str) -> PyResult<RgbImage> {
    if img.is_instance_of::<pyo3::types::PyString>() || img.hasattr("__fspath__")? {
        let path: PathBuf = img.extract()?;
        return mirrorbake_assets::read_image(&path).map_err(errors::asset);
    }
    let (shape, data) = floats(img, what, 3, 3, "(H, W, 3)")?;
    let pixels = data.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    Ok(RgbImage { width: shape[1] as u32, height: shape[0] as u32, pixels })
}

/// An RgbImage as a fresh (H, W, 3) float32 array.
fn to_array<'py>(py: Python<'py>, img: &RgbImage) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let data: Vec<f32> = bytemuck::cast_slice(&img.pixels).to_vec();
    Ok(PyArray1::from_vec(py, data).reshape([img.height as usize, img.width as usize, 3])?)
}

/// The table of a table mode, with its name, or None.
fn table_for(table: Option<&Bound<'_, PyTable>>) -> PyResult<Option<(mirrorbake_core::table::Table, String)>> {
    table.map(|t| Ok((t.get().whole()?.clone(), t.get().source.clone()))).transpose()
}

/// A mesh with its BVH, table and environment, set up once to render many views (a turntable,
/// a parameter sweep): `Scene(mesh, table, env).render(camera=...)` is `render(mesh, table,
/// env, camera=...)` without building the BVH and checking the table every call. `env` None is
/// the built-in city. TableError for a table of another mesh or a shard.
#[pyclass(frozen, module = "mirrorbake", name = "Scene")]
pub struct PyScene {
    scene: Scene,
    /// The table's K, the default of `render`'s `max_bounces`.
    table_k: Option<u8>,
}

impl PyScene {
    fn build(py: Python<'_>, mesh: &Bound<'_, PyMesh>, table: Option<&Bound<'_, PyTable>>, env: Option<&Bound<'_, PyAny>>, threads: Option<usize>) -> PyResult<PyScene> {
        let env = match env {
            Some(e) if !e.is_none() => env_of(e)?,
            _ => mirrorbake_assets::load_env(mirrorbake_assets::DEFAULT_ENV).map_err(errors::asset)?,
        };
        let table = table_for(table)?;
        let table_k = table.as_ref().map(|(t, _)| t.header.params.max_bounces);
        let mesh = &mesh.get().mesh;
        let mut scene = py.detach(|| {
            let (table, name) = match table {
                Some((t, n)) => (Some(t), n),
                None => (None, String::new()),
            };
            Scene::with_table_name(mesh.clone(), table, env, &name)
        }).map_err(errors::render)?;
        scene.threads = threads;
        Ok(PyScene { scene, table_k })
    }

    #[allow(clippy::too_many_arguments)]
    /// `max_bounces` None: `table_k` (the table's K), else 8.
    #[allow(clippy::too_many_arguments)]
    fn render_view<'py>(&self, py: Python<'py>, mode: &str, camera: Option<&Bound<'py, PyCamera>>, size: (u32, u32), spp: u32, max_bounces: Option<u32>, exposure: f32, env_rotate: f32, table_k: Option<u8>, metal: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let mode: Mode = mode.parse().map_err(errors::value)?;
        let material = material_of(metal)?;
        // The table's K unless given: a table answers for the K it was baked with only
        let max_bounces = max_bounces.unwrap_or_else(|| table_k.map_or(8, u32::from));
        if max_bounces == 0 || max_bounces > 255 {
            return Err(errors::value(format!("max_bounces {max_bounces}: K must lie in 1..=255")));
        }
        let camera = camera.map_or_else(|| mirrorbake_render::auto_camera(self.scene.mesh(), 35.0), |c| c.get().camera);
        let (width, height) = size;
        if width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(errors::value(format!("size {width}x{height}: each side must lie in 1..=16384 pixels")));
        }
        let view = View { camera, width, height, spp, max_bounces: max_bounces as u8, exposure, env_rotate_deg: env_rotate };
        let image = py.detach(|| {
            let mut image = self.scene.render_with(mode, &view, material).map_err(errors::render)?.image;
            if exposure != 0.0 {
                let scale = exposure.exp2();
                image.pixels.iter_mut().for_each(|p| *p *= scale);
            }
            Ok::<_, PyErr>(image)
        })?;
        to_array(py, &image)
    }
}

#[pymethods]
impl PyScene {
    #[new]
    #[pyo3(signature = (mesh, table = None, env = None, threads = None))]
    fn new(py: Python<'_>, mesh: &Bound<'_, PyMesh>, table: Option<&Bound<'_, PyTable>>, env: Option<&Bound<'_, PyAny>>, threads: Option<usize>) -> PyResult<PyScene> {
        PyScene::build(py, mesh, table, env, threads)
    }

    /// One view: as the module's ``render``, (H, W, 3) float32 linear × 2^exposure.
    #[pyo3(
        signature = (mode = "table-pixel", camera = None, size = (512, 512), spp = 4, max_bounces = None, exposure = 0.0, env_rotate = 0.0, metal = None),
        text_signature = "(self, mode='table-pixel', camera=None, size=(512, 512), spp=4, max_bounces=None, exposure=0.0, env_rotate=0.0, metal=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(&self, py: Python<'py>, mode: &str, camera: Option<&Bound<'py, PyCamera>>, size: (u32, u32), spp: u32, max_bounces: Option<u32>, exposure: f32, env_rotate: f32, metal: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        self.render_view(py, mode, camera, size, spp, max_bounces, exposure, env_rotate, self.table_k, metal)
    }

    fn __repr__(&self) -> String {
        format!("Scene({:?}, table: {}, env {}×{})", self.scene.mesh().source(), if self.scene.baked().is_some() { "yes" } else { "none" }, self.scene.env().width(), self.scene.env().height())
    }
}

/// `metal`: None (the mirror), a preset name ("gold", …), or (eta, k), each 3 floats R, G, B.
fn material_of(metal: Option<&Bound<'_, PyAny>>) -> PyResult<mirrorbake_core::material::Material> {
    use mirrorbake_core::material::Material;
    let Some(m) = metal.filter(|m| !m.is_none()) else { return Ok(Material::Mirror) };
    if let Ok(name) = m.extract::<String>() {
        return Material::preset(&name).map_err(errors::value);
    }
    let (eta, k): ([f32; 3], [f32; 3]) = m.extract().map_err(|_| errors::value("metal: a preset name (\"gold\", …) or (eta, k), each 3 floats R, G, B"))?;
    Material::conductor(eta.into(), k.into()).map_err(|e| errors::value(format!("metal: {e}")))
}

/// Renders `mesh` in `mode` and returns the linear radiance × 2^exposure, (H, W, 3) float32,
/// row 0 at the top: the image `mirrorbake render … -o out.exr` writes at exposure 0.
#[pyfunction]
#[pyo3(
    signature = (mesh, table = None, env = None, mode = "table-pixel", camera = None, size = (512, 512), spp = 4, max_bounces = None, exposure = 0.0, env_rotate = 0.0, threads = None, metal = None),
    text_signature = "(mesh, table=None, env=None, mode='table-pixel', camera=None, size=(512, 512), spp=4, max_bounces=None, exposure=0.0, env_rotate=0.0, threads=None, metal=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    mesh: &Bound<'py, PyMesh>,
    table: Option<&Bound<'py, PyTable>>,
    env: Option<&Bound<'py, PyAny>>,
    mode: &str,
    camera: Option<&Bound<'py, PyCamera>>,
    size: (u32, u32),
    spp: u32,
    max_bounces: Option<u32>,
    exposure: f32,
    env_rotate: f32,
    threads: Option<usize>,
    metal: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let parsed: Mode = mode.parse().map_err(errors::value)?;
    let table_k = table.map(|t| t.get().table.header.params.max_bounces);
    // Only the table modes read the table (the CLI loads none for the others)
    let scene = PyScene::build(py, mesh, if parsed.needs_table() { table } else { None }, env, threads)?;
    scene.render_view(py, mode, camera, size, spp, max_bounces, exposure, env_rotate, table_k, metal)
}

/// How far image `a` is from the reference `b` (arrays (H, W, 3) linear, or image files): the
/// metrics of ``mirrorbake compare a b`` as a dict: psnr_db, psnr_masked_db, ssim, flip,
/// flip_masked, rel_error, … `mask`: None, an (H, W) array of weights in [0, 1], or a file.
#[pyfunction]
#[pyo3(signature = (a, b, mask = None, exposure = 0.0))]
pub fn compare<'py>(py: Python<'py>, a: &Bound<'py, PyAny>, b: &Bound<'py, PyAny>, mask: Option<&Bound<'py, PyAny>>, exposure: f32) -> PyResult<Bound<'py, PyDict>> {
    let test = image_of(a, "a")?;
    let reference = image_of(b, "b")?;
    let mask = match mask {
        Some(m) if !m.is_none() => {
            if m.is_instance_of::<pyo3::types::PyString>() || m.hasattr("__fspath__")? {
                let path: PathBuf = m.extract()?;
                let (w, h, values) = mirrorbake_assets::read_mask(&path).map_err(errors::asset)?;
                if (w, h) != (reference.width, reference.height) {
                    return Err(errors::value(format!("{}: mask is {w}x{h} but the images are {}x{}", path.display(), reference.width, reference.height)));
                }
                Some(values)
            } else {
                let np = py.import("numpy")?;
                let arr = np.call_method1("asarray", (m,))?;
                let ndim: usize = arr.getattr("ndim")?.extract()?;
                if ndim != 2 {
                    return Err(errors::value(format!("mask must have shape (H, W), got {}", arr.getattr("shape")?)));
                }
                let (_, values) = floats(&arr.call_method1("reshape", ((-1isize, 1usize),))?, "mask", 2, 1, "(H, W)")?;
                Some(values)
            }
        }
        _ => None,
    };
    let metrics = py.detach(|| mirrorbake_render::compare::compare(&test, &reference, mask.as_deref(), exposure)).map_err(errors::value)?;
    let json = serde_json::to_string(&metrics).map_err(errors::value)?;
    Ok(py.import("json")?.call_method1("loads", (json,))?.cast_into::<PyDict>()?)
}

/// Reads an image as linear RGB, (H, W, 3) float32: .exr and .hdr as stored, .png and .jpg
/// decoded from sRGB.
#[pyfunction]
pub fn read_image(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyArray3<f32>>> {
    let img = py.detach(|| mirrorbake_assets::read_image(&path)).map_err(errors::asset)?;
    to_array(py, &img)
}

/// Writes an (H, W, 3) linear image by extension, atomically: .exr as linear float32 (the
/// exposure is not applied; the same bytes as the CLI's EXR of the same pixels), .png as
/// 8-bit sRGB of linear × 2^exposure, clamped.
#[pyfunction]
#[pyo3(signature = (path, image, exposure = 0.0))]
pub fn write_image(py: Python<'_>, path: PathBuf, image: &Bound<'_, PyAny>, exposure: f32) -> PyResult<()> {
    let img = image_of(image, "image")?;
    py.detach(|| mirrorbake_assets::write_image(&path, &img, exposure)).map_err(errors::asset)
}
