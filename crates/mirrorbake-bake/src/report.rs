//! The bake report: what was baked, how long it took, and the histogram of k.

use mirrorbake_core::mesh::Mesh;
use mirrorbake_core::table::Table;
use std::fmt;

#[derive(Clone, Debug, serde::Serialize)]
pub struct BakeReport {
    pub mesh: String,
    /// Vertices baked: the mesh's, or a shard's.
    pub vertices: usize,
    /// A shard's vertex range [first, end) of the mesh's vertices; absent for a whole bake.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<[usize; 2]>,
    pub triangles: usize,
    pub degenerate_dropped: usize,
    pub samples_per_vertex: usize,
    pub samples: u64,
    pub rays_traced: u64,
    pub threads: usize,
    pub bvh_secs: f64,
    pub trace_secs: f64,
    pub bake_secs: f64,
    pub rays_per_sec: f64,
    pub table_bytes: u64,
    /// Index 0: trapped; index k: samples with k reflections.
    pub k_histogram: Vec<u64>,
    /// Share of samples with k ≥ 2 or trapped.
    pub self_reflecting_share: f64,
    /// Seconds spent on the hybrid's direction masks (`bake --masks`); absent without them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub masks_secs: Option<f64>,
    /// The GPU that traced the rays (`bake --gpu`); absent for a CPU bake.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
}

impl BakeReport {
    pub fn new(mesh: &Mesh, table: &Table, threads: usize, bvh_secs: f64, trace_secs: f64, bake_secs: f64) -> BakeReport {
        let samples = table.k.len() as u64;
        BakeReport {
            mesh: mesh.source().to_string(),
            vertices: table.vertex_count(),
            shard: None,
            triangles: mesh.triangle_count(),
            degenerate_dropped: mesh.degenerate_dropped(),
            samples_per_vertex: table.sample_count(),
            samples,
            rays_traced: table.header.rays_traced,
            threads,
            bvh_secs,
            trace_secs,
            bake_secs,
            rays_per_sec: table.header.rays_traced as f64 / trace_secs.max(1e-9),
            table_bytes: table.encoded_len() as u64,
            k_histogram: table.k_histogram(),
            self_reflecting_share: table.self_reflecting_share(),
            masks_secs: None,
            device: None,
        }
    }
}

impl fmt::Display for BakeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.shard {
            Some([first, end]) => writeln!(f, "mesh           {} (shard: vertices {first}..{end}, {} triangles, {} degenerate dropped)", self.mesh, self.triangles, self.degenerate_dropped)?,
            None => writeln!(f, "mesh           {} ({} vertices, {} triangles, {} degenerate dropped)", self.mesh, self.vertices, self.triangles, self.degenerate_dropped)?,
        }
        writeln!(f, "samples        {} per vertex, {} in all", self.samples_per_vertex, self.samples)?;
        match &self.device {
            Some(gpu) => writeln!(f, "rays traced    {} ({:.2} M rays/s on the GPU: {gpu})", self.rays_traced, self.rays_per_sec / 1e6)?,
            None => writeln!(f, "rays traced    {} ({:.2} M rays/s on {} threads)", self.rays_traced, self.rays_per_sec / 1e6, self.threads)?,
        }
        writeln!(f, "time           {:.3} s (BVH {:.3} s, trace {:.3} s)", self.bake_secs, self.bvh_secs, self.trace_secs)?;
        writeln!(f, "table          {} bytes ({:.2} MB)", self.table_bytes, self.table_bytes as f64 / 1e6)?;
        if let Some(secs) = self.masks_secs {
            writeln!(f, "masks          direction masks for hybrid in {secs:.3} s (in the time above)")?;
        }
        write!(f, "k histogram   ")?;
        for (k, &count) in self.k_histogram.iter().enumerate().skip(1) {
            write!(f, " k={k}: {count}")?;
        }
        writeln!(f, " trapped: {}", self.k_histogram[0])?;
        write!(f, "self-reflecting samples (k ≥ 2 or trapped): {:.2} %", 100.0 * self.self_reflecting_share)
    }
}
