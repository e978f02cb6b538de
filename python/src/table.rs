//! `mirrorbake.Table`, `bake` and the shard merge: the baked self-reflection table of a mesh
//! (or of a range of its vertices), its file (`docs/table-format.md`), and the bake itself,
//! run with the GIL released on a thread of its own while this thread draws progress and
//! watches for Ctrl-C.

use crate::arrays::view;
use crate::errors;
use crate::mesh::PyMesh;
use mirrorbake_bake::{bake_shard, BakeOptions, ShardOutput};
use mirrorbake_core::table::shard::is_shard_file;
use mirrorbake_core::table::{merge, BakeParams, Encoding, Shard, Table};
use numpy::{PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyRange, PyTuple};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

/// A baked self-reflection table: for each vertex and each of its S sample rays, the number
/// of reflections k on the object (1..K, 0 = still on the object after K) and, for k ≥ 2, the
/// exit direction (an index into the 32,514-direction grid). Or a shard: the same for a
/// range of the mesh's vertices, for ``Table.merge``.
#[pyclass(frozen, module = "mirrorbake", name = "Table")]
pub struct PyTable {
    pub table: Table,
    /// A shard's (first vertex, the mesh's vertex count).
    pub shard: Option<(u32, u32)>,
    /// The bake's report (`mirrorbake bake --json`'s fields), for tables baked in this process
    /// or pickled from one.
    pub report: Option<serde_json::Value>,
    /// Where it came from, for messages: its file, or "bake of MESH".
    pub source: String,
}

impl PyTable {
    fn to_shard(&self) -> Option<Shard> {
        self.shard.map(|(first_vertex, mesh_vertex_count)| Shard { table: self.table.clone(), first_vertex, mesh_vertex_count })
    }

    fn encode(&self) -> Vec<u8> {
        match self.shard {
            Some(_) => self.to_shard().expect("a shard").to_bytes(),
            None => self.table.to_bytes(),
        }
    }

    fn decode(source: &str, bytes: &[u8]) -> PyResult<PyTable> {
        if is_shard_file(bytes) {
            let s = Shard::from_bytes(source, bytes).map_err(errors::table)?;
            Ok(PyTable { shard: Some((s.first_vertex, s.mesh_vertex_count)), table: s.table, report: None, source: source.to_string() })
        } else {
            let table = Table::from_bytes(source, bytes).map_err(errors::table)?;
            Ok(PyTable { table, shard: None, report: None, source: source.to_string() })
        }
    }

    /// The whole table, or the error a renderer gives for a shard.
    pub fn whole(&self) -> PyResult<&Table> {
        match self.shard {
            None => Ok(&self.table),
            Some((first, mesh_vertices)) => Err(errors::table(mirrorbake_core::table::TableError::Shard {
                path: self.source.clone(),
                first,
                end: first + self.table.header.vertex_count,
                mesh_vertices,
            })),
        }
    }

    fn first_vertex(&self) -> usize {
        self.shard.map_or(0, |s| s.0 as usize)
    }
}

#[pymethods]
impl PyTable {
    /// Reads a table or shard file. FileNotFoundError for a missing file, TableError (a
    /// ValueError) for one that is not a valid table.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyTable> {
        let name = path.display().to_string();
        let bytes = py.detach(|| std::fs::read(&path)).map_err(|e| errors::io_error(&e, format!("{name}: cannot read: {e}")))?;
        py.detach(|| PyTable::decode(&name, &bytes))
    }

    /// A table from the bytes of a table file (what ``to_bytes`` gives).
    #[staticmethod]
    #[pyo3(signature = (data, name = "bytes"))]
    fn from_bytes(data: &[u8], name: &str) -> PyResult<PyTable> {
        PyTable::decode(name, data)
    }

    /// Writes the table file atomically (temporary file, then rename): the same bytes as
    /// ``mirrorbake bake`` writes for the same mesh and options.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let bytes = py.detach(|| self.encode());
        mirrorbake_core::table::format::write_atomic(&path, &bytes).map_err(|e| errors::io_error(&e, format!("{}: cannot write: {e}", path.display())))
    }

    /// The table file's bytes.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let bytes = py.detach(|| self.encode());
        PyBytes::new(py, &bytes)
    }

    /// Joins shards (``bake(mesh, vertices=range(a, b))``), in any order, into the whole
    /// table: the same bytes as one bake of every vertex. ValueError when shards are missing,
    /// overlap, or come from different meshes or bake options.
    #[staticmethod]
    fn merge(py: Python<'_>, shards: &Bound<'_, PyAny>) -> PyResult<PyTable> {
        let mut held: Vec<Bound<'_, PyTable>> = vec![];
        for item in shards.try_iter()? {
            let item = item?;
            let t = item.cast::<PyTable>().map_err(|_| pyo3::exceptions::PyTypeError::new_err(format!("Table.merge takes Tables (shards), got a {}", item.get_type().name().map(|n| n.to_string()).unwrap_or_default())))?;
            held.push(t.clone());
        }
        let mut parts: Vec<(String, Shard)> = vec![];
        for (i, t) in held.iter().enumerate() {
            let t = t.get();
            match t.to_shard() {
                Some(s) => parts.push((format!("shard {i} ({})", t.source), s)),
                None => return Err(errors::value(format!("shard {i} ({}) is a whole table, not a shard", t.source))),
            }
        }
        let table = py.detach(|| {
            let named: Vec<(&str, &Shard)> = parts.iter().map(|(n, s)| (n.as_str(), s)).collect();
            merge(&named)
        });
        let table = table.map_err(errors::merge)?;
        Ok(PyTable { table, shard: None, report: None, source: format!("merge of {} shards", parts.len()) })
    }

    /// Reflection counts, (V, S) uint8 per vertex and sample, read-only: 1..K, or 0 where
    /// the path is still on the object after K reflections (black). In a flag-only table, 0
    /// marks every sample with k ≠ 1. For a shard, V is its vertex count.
    #[getter]
    fn k<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let t = &slf.get().table;
        // SAFETY: the table lives in this frozen object and never changes.
        unsafe { view(&t.k, (t.vertex_count(), t.sample_count()), slf.clone().into_any()) }
    }

    /// Exit directions, (V, S) uint16, read-only: for k ≥ 2 the index of the exit direction
    /// in the lat-long grid (``exit_directions``); 0 (unused) elsewhere.
    #[getter]
    fn exit<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<u16>>> {
        let t = &slf.get().table;
        // SAFETY: as `k`.
        unsafe { view(&t.exit, (t.vertex_count(), t.sample_count()), slf.clone().into_any()) }
    }

    /// The world-space unit direction of every exit index, (D, 3) float32 (D = 32,514 for
    /// the paper's grid): ``exit_directions()[table.exit]`` gives each sample's direction.
    fn exit_directions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let q = self.table.header.params.quantizer;
        let dirs: Vec<f32> = (0..q.count()).flat_map(|i| q.decode(i).to_array()).collect();
        let n = dirs.len() / 3;
        let arr = numpy::PyArray1::from_vec(py, dirs);
        arr.reshape([n, 3]).expect("3 floats per direction")
    }

    /// Bytes of the table file (what ``save`` writes).
    #[getter]
    fn nbytes(&self, py: Python<'_>) -> usize {
        match self.shard {
            None => py.detach(|| self.table.encoded_len()),
            Some(_) => py.detach(|| self.encode().len()),
        }
    }

    /// The bake's report as a dict (rays_per_sec, k_histogram, bake_secs, …; the keys of
    /// ``mirrorbake bake --json``), or None for a table loaded or merged.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(r) = &self.report else { return Ok(None) };
        Ok(Some(py.import("json")?.call_method1("loads", (r.to_string(),))?))
    }

    /// k histogram over all samples: entry 0 trapped, entry k the samples with k reflections.
    fn k_histogram(&self) -> Vec<u64> {
        self.table.k_histogram()
    }

    /// The mesh vertices this table holds: range(0, V) for a whole table, range(a, b) for a shard.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyRange>> {
        let a = self.first_vertex();
        PyRange::new(py, a as isize, (a + self.table.vertex_count()) as isize)
    }
    #[getter]
    fn is_shard(&self) -> bool {
        self.shard.is_some()
    }
    /// Vertices of the mesh it was baked from (for a shard, the whole mesh's).
    #[getter]
    fn mesh_vertex_count(&self) -> usize {
        self.shard.map_or(self.table.vertex_count(), |s| s.1 as usize)
    }
    #[getter]
    fn mesh_fingerprint(&self) -> u64 {
        self.table.header.mesh_fingerprint
    }
    /// S, sample rays per vertex (257 for the paper).
    #[getter]
    fn sample_count(&self) -> usize {
        self.table.sample_count()
    }
    /// The sample layout, e.g. "latlong:16x16" (the paper's).
    #[getter]
    fn samples(&self) -> String {
        self.table.header.params.layout.to_string()
    }
    /// K, reflections counted on the object.
    #[getter]
    fn max_bounces(&self) -> u8 {
        self.table.header.params.max_bounces
    }
    /// How the file stores it, e.g. "sparse+latlong16+zstd+full" (the compact preset).
    #[getter]
    fn encoding(&self) -> String {
        self.table.header.encoding().to_string()
    }
    /// True for a flags table (1 bit per sample): only mode "hybrid" can use it.
    #[getter]
    fn is_flag_only(&self) -> bool {
        self.table.is_flag_only()
    }
    /// True when the table carries hybrid's direction masks (`bake(masks=True)`, the flags
    /// preset); without them a hybrid render computes them when it starts.
    #[getter]
    fn has_direction_masks(&self) -> bool {
        self.table.masks.is_some()
    }
    #[getter]
    fn rays_traced(&self) -> u64 {
        self.table.header.rays_traced
    }
    /// Where the table came from: its file, or the bake or merge that made it.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    /// Same contents and the same kind (both whole tables, or shards of the same range).
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        match other.cast::<PyTable>() {
            Ok(o) => {
                let o = o.get();
                o.shard == self.shard && o.table == self.table
            }
            Err(_) => false,
        }
    }

    fn __repr__(&self) -> String {
        let what = match self.shard {
            Some((first, n)) => format!("shard of vertices {first}..{} of {n}", first as usize + self.table.vertex_count()),
            None => format!("{} vertices", self.table.vertex_count()),
        };
        format!("Table({what} × {} samples, K = {}, {})", self.table.sample_count(), self.table.header.params.max_bounces, self.table.header.encoding())
    }

    /// Pickles as its file bytes (and the report), so shards come back from Dask workers.
    fn __reduce__<'py>(slf: Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let t = slf.get();
        let report = t.report.as_ref().map(|r| r.to_string());
        let f = py.import("mirrorbake._mirrorbake")?.getattr("_table_from_pickle")?;
        let args = (PyBytes::new(py, &t.encode()), t.source.clone(), report).into_pyobject(py)?;
        Ok((f, args))
    }
}

/// The inverse of `Table.__reduce__`.
#[pyfunction]
pub fn _table_from_pickle(data: &[u8], source: &str, report: Option<&str>) -> PyResult<PyTable> {
    let mut t = PyTable::decode(source, data)?;
    t.report = report.and_then(|r| serde_json::from_str(r).ok());
    Ok(t)
}

/// Bakes the self-reflection table of `mesh` (the paper's precomputation).
///
/// The GIL is released while the bake runs on a thread of its own; this thread wakes every
/// 50 ms to call `progress(done, total)` (vertices) and to check for signals, so Ctrl-C stops
/// the bake with KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (mesh, preset = "compact", samples = "paper", max_bounces = 8, threads = None, vertices = None, encoding = None, progress = None, masks = None))]
#[allow(clippy::too_many_arguments)]
pub fn bake(
    py: Python<'_>,
    mesh: &Bound<'_, PyMesh>,
    preset: &str,
    samples: &str,
    max_bounces: u32,
    threads: Option<usize>,
    vertices: Option<(usize, usize)>,
    encoding: Option<&str>,
    progress: Option<Bound<'_, PyAny>>,
    masks: Option<bool>,
) -> PyResult<PyTable> {
    // Parameters, as `mirrorbake bake` takes them
    let mut enc = Encoding::preset(preset).map_err(errors::value)?;
    if let Some(spec) = encoding {
        enc = Encoding::parse(spec).map_err(errors::value)?;
    }
    let params = BakeParams::try_new(samples, max_bounces).map_err(errors::value)?;
    let mesh = &mesh.get().mesh;
    let whole = vertices.is_none();
    // As `mirrorbake bake`: the flags preset carries hybrid's direction masks unless asked
    // not to; a shard never does (they are per triangle)
    let masks = masks.unwrap_or(whole && enc.contents == mirrorbake_core::table::Contents::FlagOnly);
    if masks && !whole {
        return Err(errors::value("masks=True with vertices: a shard cannot carry direction masks (they are per triangle, the shard per vertex)"));
    }
    let range = match vertices {
        Some((a, b)) => a..b,
        None => 0..mesh.vertex_count(),
    };
    let total = range.len() as u64;

    // Bake on a thread of our own, the GIL released
    let done = Arc::new(AtomicU64::new(0));
    let cancel = Arc::new(AtomicBool::new(false));
    let done2 = done.clone();
    let options = BakeOptions {
        threads,
        progress: Some(Arc::new(move |d, _| {
            done2.fetch_max(d, Ordering::Relaxed);
        })),
        cancel: Some(cancel.clone()),
        direction_masks: masks,
    };
    let (tx, rx) = mpsc::channel::<()>();
    let rx = Mutex::new(rx);
    let result = std::thread::scope(|scope| -> PyResult<_> {
        let worker = scope.spawn(|| {
            // A whole bake goes through `bake` (which alone computes the masks); its table is
            // the one-shard case of a shard bake, byte for byte
            let out = if whole {
                mirrorbake_bake::bake(mesh, &params, &options).map(|o| ShardOutput { shard: Shard { table: o.table, first_vertex: 0, mesh_vertex_count: mesh.vertex_count() as u32 }, report: o.report })
            } else {
                bake_shard(mesh, &params, range.clone(), &options)
            };
            drop(tx);
            out
        });
        // Watch, under the GIL every 50 ms: signals (Ctrl-C cancels), then progress
        let mut reported = u64::MAX;
        loop {
            // The worker drops `tx` when it ends (or panics): the channel disconnects.
            let finished = py.detach(|| matches!(rx.lock().map(|r| r.recv_timeout(Duration::from_millis(50))), Ok(Err(mpsc::RecvTimeoutError::Disconnected)) | Err(_)));
            let mut watch = || -> PyResult<()> {
                py.check_signals()?;
                let d = done.load(Ordering::Relaxed).min(total);
                if let Some(p) = &progress {
                    if d != reported || finished {
                        p.call1((d, total))?;
                        reported = d;
                    }
                }
                Ok(())
            };
            if let Err(e) = watch() {
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(|| worker.join());
                return Err(e);
            }
            if finished {
                break;
            }
        }
        let out = py.detach(|| worker.join()).map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("the bake thread panicked"))?;
        out.map_err(errors::bake)
    })?;

    // Store with the chosen encoding
    let mut report = result.report;
    let shard = result.shard;
    if whole {
        report.shard = None;
    }
    let table = py.detach(|| shard.table.with_encoding(enc));
    let source = format!("bake of {}", mesh.source());
    let out = if whole {
        PyTable { table, shard: None, report: None, source }
    } else {
        PyTable { table, shard: Some((shard.first_vertex, shard.mesh_vertex_count)), report: None, source: format!("{source} vertices {}..{}", range.start, range.end) }
    };
    report.table_bytes = py.detach(|| out.encode().len()) as u64;
    let report = serde_json::to_value(&report).map_err(errors::value)?;
    Ok(PyTable { report: Some(report), ..out })
}
