//! A mesh dropped on the viewer's window, baked there: the file is read by the caller's loader
//! (the CLI passes mirrorbake-assets', so OBJ, PLY, STL and glTF/GLB), baked on the viewer's own
//! GPU ([`crate::bake`]) on a thread of its own while the window keeps drawing, its progress on
//! the panel; when the bake is done the viewer shows the new mesh with its table.

use crate::context::GpuContext;
use mirrorbake_bake::{BakeOptions, BakeReport};
use mirrorbake_core::{mesh::Mesh, table::BakeParams, table::Table};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Instant;

/// Reads a dropped file into a mesh, or says why not (naming the file).
#[derive(Clone)]
pub struct MeshLoader(pub Arc<dyn Fn(&Path) -> Result<Mesh, String> + Send + Sync>);

impl std::fmt::Debug for MeshLoader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("MeshLoader")
    }
}

/// What a finished bake hands back.
pub struct Baked {
    pub mesh: Mesh,
    pub table: Table,
    pub report: BakeReport,
}

/// A bake in progress. Dropping it cancels the bake (within one batch).
pub struct DropBake {
    /// The mesh's source, for the panel.
    pub name: String,
    pub vertices: u64,
    done: Arc<AtomicU64>,
    cancel: Arc<AtomicBool>,
    result: mpsc::Receiver<Result<Baked, String>>,
    started: Instant,
}

impl DropBake {
    /// Loads `path` with `load` and starts baking it with `params` on `ctx`'s device.
    ///
    /// # Errors
    /// The loader's message (an unreadable or malformed file).
    pub fn start(ctx: &GpuContext, path: &Path, load: &MeshLoader, params: BakeParams) -> Result<DropBake, String> {
        let mesh = (load.0)(path)?;
        let name = mesh.source().to_string();
        let vertices = mesh.vertex_count() as u64;
        let done = Arc::new(AtomicU64::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, result) = mpsc::channel();
        let ctx = ctx.clone();
        let (done2, cancel2) = (done.clone(), cancel.clone());
        std::thread::Builder::new()
            .name("mirrorbake drop bake".into())
            .spawn(move || {
                let options = BakeOptions { progress: Some(Arc::new(move |d, _| done2.store(d, Ordering::Relaxed))), cancel: Some(cancel2), ..Default::default() };
                let out = crate::bake::bake(&ctx, &mesh, &params, &options).map_err(|e| format!("baking {}: {e}", mesh.source()));
                let _ = tx.send(out.map(|o| Baked { mesh, table: o.table, report: o.report }));
            })
            .map_err(|e| format!("could not start the bake thread: {e}"))?;
        Ok(DropBake { name, vertices, done, cancel, result, started: Instant::now() })
    }

    /// The finished bake, once (`None` while it runs).
    pub fn poll(&self) -> Option<Result<Baked, String>> {
        match self.result.try_recv() {
            Ok(r) => Some(r),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err(format!("the bake of {} stopped without a result", self.name))),
        }
    }

    /// Vertices baked so far.
    pub fn done(&self) -> u64 {
        self.done.load(Ordering::Relaxed)
    }

    /// One line for the panel: share done, rate and time left.
    pub fn status(&self) -> String {
        let done = self.done();
        let secs = self.started.elapsed().as_secs_f64();
        let rate = done as f64 / secs.max(1e-9);
        let left = if done > 0 { format!(", {:.0} s left", (self.vertices - done) as f64 / rate) } else { String::new() };
        format!("baking {} on the GPU: {:.0} % ({:.0} vertices/s{left})", self.name, 100.0 * done as f64 / self.vertices.max(1) as f64, rate)
    }
}

impl Drop for DropBake {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}
