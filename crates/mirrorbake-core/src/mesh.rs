//! The triangle mesh every part of mirrorbake works on: positions, unit vertex normals and
//! triangles, validated once on construction (SPEC "Conventions": meshes are used as given;
//! the file's normals where it has them, otherwise smooth area-weighted ones).

use glam::Vec3;
use thiserror::Error;

/// Why a mesh was refused. `source` names the file (or built-in) it came from.
#[derive(Debug, Error)]
pub enum MeshError {
    #[error("{file}: vertex {index} has a non-finite coordinate {value:?}")]
    NonFinitePosition { file: String, index: usize, value: [f32; 3] },
    #[error("{file}: normal {index} is not finite or has zero length: {value:?}")]
    BadNormal { file: String, index: usize, value: [f32; 3] },
    #[error("{file}: triangle {triangle} refers to vertex {index}, but there are only {vertex_count} vertices")]
    IndexOutOfRange { file: String, triangle: usize, index: u32, vertex_count: usize },
    #[error("{file}: {normals} normals for {positions} positions")]
    NormalCountMismatch { file: String, normals: usize, positions: usize },
    #[error("{file}: the mesh has no triangles{detail}")]
    NoTriangles { file: String, detail: String },
    #[error("{file}: {count} vertices is more than a table can index (at most {max})")]
    TooManyVertices { file: String, count: usize, max: usize },
}

/// A validated triangle mesh with one unit normal per vertex.
/// |n|² within this of 1 counts as unit length: a few f32 ulps, far below any normal a file
/// rounds to fewer digits.
const UNIT_TOLERANCE: f32 = 4.0 * f32::EPSILON;

#[derive(Clone, Debug)]
pub struct Mesh {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// Triangles dropped on construction because their area was zero.
    degenerate_dropped: usize,
    /// Where the mesh came from, for messages.
    file: String,
}

/// `c[0]·(1 − b1 − b2) + c[1]·b1 + c[2]·b2`: a triangle's corner values at barycentrics (b1, b2),
/// in the one order of operations every caller shares (a hit point is the same bits wherever
/// it is computed).
#[inline]
pub fn interpolate(c: [Vec3; 3], b1: f32, b2: f32) -> Vec3 {
    c[0] * (1.0 - b1 - b2) + c[1] * b1 + c[2] * b2
}

/// Corner normals interpolated at (b1, b2) and renormalised; `None` where they cancel.
#[inline]
pub fn interpolate_normal(n: [Vec3; 3], b1: f32, b2: f32) -> Option<Vec3> {
    interpolate(n, b1, b2).try_normalize()
}

impl Mesh {
    /// Builds a mesh from raw parts: checks that every coordinate is finite and every index is in
    /// range, drops zero-area triangles (counted in [`Mesh::degenerate_dropped`]), and uses
    /// `normals` when given (normalised) or computes smooth area-weighted ones.
    ///
    /// # Errors
    /// A [`MeshError`] naming `source` and the offending element.
    pub fn new(
        source: impl Into<String>,
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Mesh, MeshError> {
        let source = source.into();
        // Validate positions and indices
        if positions.len() > u32::MAX as usize / 2 {
            return Err(MeshError::TooManyVertices { file: source, count: positions.len(), max: u32::MAX as usize / 2 });
        }
        if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
            return Err(MeshError::NonFinitePosition { file: source, index, value: positions[index].to_array() });
        }
        for (triangle, tri) in triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(MeshError::IndexOutOfRange { file: source, triangle, index, vertex_count: positions.len() });
            }
        }
        // Drop degenerate triangles (zero area or repeated corners)
        let input_count = triangles.len();
        let triangles: Vec<[u32; 3]> = triangles
            .into_iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                t[0] != t[1] && t[1] != t[2] && t[0] != t[2] && (b - a).cross(c - a).length_squared() > 0.0
            })
            .collect();
        let degenerate_dropped = input_count - triangles.len();
        if triangles.is_empty() {
            let detail = if input_count > 0 { format!(" ({input_count} were all degenerate)") } else { String::new() };
            return Err(MeshError::NoTriangles { file: source, detail });
        }
        // Normals: the file's, else smooth area-weighted
        let normals = match normals {
            Some(normals) => {
                if normals.len() != positions.len() {
                    return Err(MeshError::NormalCountMismatch { file: source, normals: normals.len(), positions: positions.len() });
                }
                let mut unit = Vec::with_capacity(normals.len());
                for (index, n) in normals.iter().enumerate() {
                    // A normal already unit to f32 precision is kept bit for bit, so that a mesh
                    // written out and read back (a GLB export) keeps its fingerprint: normalising
                    // again may move the last bit, and back again on the next read.
                    if n.is_finite() && (n.length_squared() - 1.0).abs() <= UNIT_TOLERANCE {
                        unit.push(*n);
                        continue;
                    }
                    match n.try_normalize() {
                        Some(n) => unit.push(n),
                        None => return Err(MeshError::BadNormal { file: source, index, value: n.to_array() }),
                    }
                }
                unit
            }
            None => area_weighted_normals(&positions, &triangles),
        };
        Ok(Mesh { positions, normals, triangles, degenerate_dropped, file: source })
    }

    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }
    pub fn degenerate_dropped(&self) -> usize {
        self.degenerate_dropped
    }
    /// The file path or built-in name the mesh came from.
    pub fn source(&self) -> &str {
        &self.file
    }

    /// Axis-aligned bounds `(min, max)` of the vertex positions.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)))
    }

    /// Length of the bounding box diagonal: the scale every epsilon is relative to.
    pub fn extent(&self) -> f32 {
        let (lo, hi) = self.bounds();
        (hi - lo).length()
    }

    /// The geometric (face) normal of triangle `t`, unit length, by the winding order.
    pub fn face_normal(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.triangles[t].map(|i| self.positions[i as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// The shading normal at barycentrics (b1, b2) of triangle `t`: the vertex normals
    /// interpolated and renormalised (SPEC "Material").
    pub fn shading_normal(&self, t: usize, b1: f32, b2: f32) -> Vec3 {
        let corners = self.triangles[t].map(|i| self.normals[i as usize]);
        interpolate_normal(corners, b1, b2).unwrap_or_else(|| self.face_normal(t))
    }

    /// A 64-bit fingerprint of the geometry (positions, normals, triangles, as bit patterns), so
    /// a table can refuse a mesh it was not baked from.
    pub fn fingerprint(&self) -> u64 {
        let mut hasher = xxhash_rust::xxh3::Xxh3::new();
        hasher.update(&(self.positions.len() as u64).to_le_bytes());
        hasher.update(&(self.triangles.len() as u64).to_le_bytes());
        for p in &self.positions {
            for c in p.to_array() {
                hasher.update(&c.to_le_bytes());
            }
        }
        for n in &self.normals {
            for c in n.to_array() {
                hasher.update(&c.to_le_bytes());
            }
        }
        for t in &self.triangles {
            for i in t {
                hasher.update(&i.to_le_bytes());
            }
        }
        hasher.digest()
    }
}

/// Smooth vertex normals: each vertex gets the sum of its triangles' unnormalised cross products
/// (so larger triangles weigh more), normalised. A vertex used by no triangle gets +Y.
pub fn area_weighted_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let area_normal = (b - a).cross(c - a);
        for &i in t {
            sums[i as usize] += area_normal;
        }
    }
    sums.into_iter().map(|n| n.try_normalize().unwrap_or(Vec3::Y)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        (p, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn computed_normals_follow_winding() {
        let (p, t) = quad();
        let mesh = Mesh::new("quad", p, None, t).unwrap();
        for n in mesh.normals() {
            assert!((*n - Vec3::Z).length() < 1e-6);
        }
    }

    #[test]
    fn degenerate_triangles_are_dropped_and_counted() {
        let (p, mut t) = quad();
        t.push([0, 0, 1]);
        t.push([0, 1, 1]);
        let mesh = Mesh::new("quad", p, None, t).unwrap();
        assert_eq!(mesh.triangle_count(), 2);
        assert_eq!(mesh.degenerate_dropped(), 2);
    }

    #[test]
    fn bad_inputs_name_the_element() {
        let (mut p, t) = quad();
        p[2].y = f32::NAN;
        let e = Mesh::new("bad.obj", p, None, t.clone()).unwrap_err().to_string();
        assert!(e.contains("bad.obj") && e.contains("vertex 2"), "{e}");
        let (p, _) = quad();
        let e = Mesh::new("bad.obj", p.clone(), None, vec![[0, 1, 7]]).unwrap_err().to_string();
        assert!(e.contains("triangle 0") && e.contains('7'), "{e}");
        let e = Mesh::new("empty.obj", p, None, vec![]).unwrap_err().to_string();
        assert!(e.contains("no triangles"), "{e}");
    }

    #[test]
    fn fingerprint_changes_with_geometry() {
        let (p, t) = quad();
        let a = Mesh::new("a", p.clone(), None, t.clone()).unwrap();
        let mut p2 = p;
        p2[1].x = 1.0001;
        let b = Mesh::new("b", p2, None, t).unwrap();
        assert_ne!(a.fingerprint(), b.fingerprint());
        assert_eq!(a.fingerprint(), a.clone().fingerprint());
    }
}
