//! The built-in Utah teapot: Newell's 32 Bézier patches (the three.js `TeapotGeometry` layout:
//! body + lid + bottom, `fitLid`, Blinn proportions), each tessellated 20 × 20, welded into one
//! smooth surface: the paper's 12,801 vertices (SPEC "The method of the paper"), the same surface
//! as `../shared/assets/mesh/teapot.obj`.
//!
//! Geometry, as built here:
//! - +Y up, spout toward +X, handle toward −X; bounding box centred at the origin, largest extent
//!   (along X, spout tip to handle) exactly 2.0.
//! - 12,802 vertices: 12,801 unique positions, plus one duplicate where the handle's lower end
//!   touches the body (so the handle's and the body's normals are not averaged there).
//! - 25,440 triangles (32 · 20 · 20 · 2 minus the 160 zero-area ones at the lid and bottom poles),
//!   wound counter-clockwise seen from outside; smooth area-weighted normals.
//! - Parts: rim + body + lid + bottom form one connected surface; the handle and the spout are
//!   separate open tubes that pierce the body, as in Newell's data.

use super::teapot_data::{PATCHES, VERTICES};
use mirrorbake_core::glam::{DVec3, Vec3};
use mirrorbake_core::mesh::Mesh;
use rustc_hash::FxHashMap as HashMap;
use std::sync::OnceLock;

/// Segments per patch edge (the paper's 12,801 vertices come from 20).
pub const TEAPOT_SEGMENTS: usize = 20;
/// The most `teapot:SEGMENTS` builds: 32 · 400² ≈ 5 M vertices (about 0.2 GB of mesh).
pub const MAX_TEAPOT_SEGMENTS: usize = 400;

/// Lid patches (20–27) are scaled in X and Y by this (three.js `fitLid`).
const FIT_LID_SCALE: f64 = 1.077;
/// Welding tolerance, relative to the bounding-box diagonal.
const WELD_REL: f64 = 1e-6;
/// The lid's rim lies 1e-4 (in patch units) outside the body's rim because `fitLid` scales by
/// 1.077 rather than 1.4 / 1.3; boundary vertices this close (relative to the diagonal) are snapped.
const RIM_SNAP_REL: f64 = 1e-4;

/// Which connected part a patch belongs to: 0 = rim/body/lid/bottom, 1 = handle, 2 = spout.
fn patch_part(patch: usize) -> u8 {
    match patch {
        12..=15 => 1,
        16..=19 => 2,
        _ => 0,
    }
}

/// The cubic Bernstein basis at `t`.
fn bernstein(t: f64) -> [f64; 4] {
    let u = 1.0 - t;
    [u * u * u, 3.0 * t * u * u, 3.0 * t * t * u, t * t * t]
}

/// Builds the teapot with `segments` (at least 2) per patch edge: 64 n² − 8 n triangles after the
/// zero-area pole triangles are dropped; see the module docs for n = 20.
pub fn teapot_with_segments(segments: usize) -> Mesh {
    let segments = segments.max(2);
    let per_row = segments + 1;

    // Evaluate every patch on a (segments + 1)² grid, Z-up patch space → Y-up world
    let mut points: Vec<DVec3> = Vec::with_capacity(PATCHES.len() * per_row * per_row);
    let mut triangles: Vec<[usize; 3]> = Vec::new();
    let mut tri_part: Vec<u8> = Vec::new();
    for (patch, indices) in PATCHES.iter().enumerate() {
        let lid = (20..28).contains(&patch);
        let control: Vec<DVec3> = indices
            .iter()
            .map(|&i| {
                let [x, y, z] = VERTICES[i as usize];
                let xy = if lid { FIT_LID_SCALE } else { 1.0 };
                DVec3::new(x * xy, y * xy, z)
            })
            .collect();
        let base = points.len();
        for s_step in 0..per_row {
            let bs = bernstein(s_step as f64 / segments as f64);
            for t_step in 0..per_row {
                let bt = bernstein(t_step as f64 / segments as f64);
                let mut p = DVec3::ZERO;
                for r in 0..4 {
                    for c in 0..4 {
                        p += control[r * 4 + c] * (bs[r] * bt[c]);
                    }
                }
                // three.js: (x, y, z) → (x, z, −y), a proper rotation, so winding is kept
                points.push(DVec3::new(p.x, p.z, -p.y));
            }
        }
        for s_step in 0..segments {
            for t_step in 0..segments {
                let v1 = base + s_step * per_row + t_step;
                let v2 = v1 + 1;
                let v3 = v2 + per_row;
                let v4 = v1 + per_row;
                triangles.push([v1, v2, v3]);
                triangles.push([v1, v3, v4]);
                tri_part.push(patch_part(patch));
                tri_part.push(patch_part(patch));
            }
        }
    }

    // Weld coincident vertices (patch edges, poles)
    let (lo, hi) = bounds(&points);
    let diagonal = (hi - lo).length();
    let mut remap = weld(&points, &(0..points.len()).collect::<Vec<_>>(), WELD_REL * diagonal);
    let resolve = |remap: &[usize], t: &[usize; 3]| t.map(|i| remap[i]);

    // Snap the lid's rim onto the body's rim: boundary vertices only
    let welded: Vec<[usize; 3]> = triangles.iter().map(|t| resolve(&remap, t)).collect();
    let boundary = boundary_vertices(&welded);
    let snap = weld(&points, &boundary, RIM_SNAP_REL * diagonal);
    for r in remap.iter_mut() {
        *r = snap[*r];
    }

    // Compact to the used vertices in first-use order; a vertex shared by two parts (the handle's
    // lower end touching the body) gets one copy per part, so normals are not averaged across parts
    let mut new_index: HashMap<(usize, u8), u32> = HashMap::default();
    let mut positions: Vec<DVec3> = Vec::new();
    let mut owner_part: Vec<u8> = Vec::new();
    let mut first_part: HashMap<usize, u8> = HashMap::default();
    let mut out_triangles: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
    let mut pending_duplicates: Vec<(usize, u8)> = Vec::new();
    for (t, &part) in triangles.iter().zip(&tri_part) {
        for &v in t {
            let v = remap[v];
            let owner = *first_part.entry(v).or_insert(part);
            if owner == part && !new_index.contains_key(&(v, part)) {
                new_index.insert((v, part), positions.len() as u32);
                positions.push(points[v]);
                owner_part.push(part);
            } else if owner != part && !new_index.contains_key(&(v, part)) && !pending_duplicates.contains(&(v, part)) {
                pending_duplicates.push((v, part));
            }
        }
    }
    // Duplicates go at the end so the first 12,801 vertices are the unique positions
    for &(v, part) in &pending_duplicates {
        new_index.insert((v, part), positions.len() as u32);
        positions.push(points[v]);
        owner_part.push(part);
    }
    for (t, &part) in triangles.iter().zip(&tri_part) {
        out_triangles.push(t.map(|v| new_index[&(remap[v], part)]));
    }

    // Centre the bounding box, scale the largest extent to 2.0
    let (lo, hi) = bounds(&positions);
    let centre = (lo + hi) * 0.5;
    let scale = 2.0 / (hi - lo).max_element();
    let positions: Vec<Vec3> = positions.iter().map(|p| ((*p - centre) * scale).as_vec3()).collect();

    // Zero-area pole triangles are dropped by Mesh::new; the pole vertex keeps the ring's normal
    let name = if segments == TEAPOT_SEGMENTS { "teapot".to_string() } else { format!("teapot:{segments}") };
    Mesh::new(&name, positions, None, out_triangles).expect("the built-in teapot is a valid mesh")
}

/// The built-in teapot (20 segments per patch edge). Built once per process, then cloned.
pub fn teapot() -> Mesh {
    static TEAPOT: OnceLock<Mesh> = OnceLock::new();
    TEAPOT.get_or_init(|| teapot_with_segments(TEAPOT_SEGMENTS)).clone()
}

fn bounds(points: &[DVec3]) -> (DVec3, DVec3) {
    points.iter().fold((DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}

/// Greedy welding of `candidates` (indices into `points`, in order) within `tolerance`: each one
/// maps to the first earlier candidate within reach, else to itself. Returns a map over all points
/// (non-candidates map to themselves).
fn weld(points: &[DVec3], candidates: &[usize], tolerance: f64) -> Vec<usize> {
    let mut remap: Vec<usize> = (0..points.len()).collect();
    if tolerance.is_nan() || tolerance <= 0.0 {
        return remap;
    }
    let cell = tolerance;
    let key = |p: DVec3| -> [i64; 3] { (p / cell).floor().as_i64vec3().to_array() };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::default();
    for &i in candidates {
        let p = points[i];
        let k = key(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        if let Some(&j) = list.iter().find(|&&j| points[j].distance(p) <= tolerance) {
                            found = Some(j);
                            break 'search;
                        }
                    }
                }
            }
        }
        match found {
            Some(j) => remap[i] = j,
            None => grid.entry(k).or_default().push(i),
        }
    }
    remap
}

/// Vertices on an edge used by exactly one non-degenerate triangle, in ascending order.
fn boundary_vertices(triangles: &[[usize; 3]]) -> Vec<usize> {
    let mut edges: HashMap<(usize, usize), u32> = HashMap::default();
    for t in triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            continue;
        }
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut vertices: Vec<usize> = edges.iter().filter(|(_, &n)| n == 1).flat_map(|(&(a, b), _)| [a, b]).collect();
    vertices.sort_unstable();
    vertices.dedup();
    vertices
}
