//! The built-in `sphere`: an icosphere of radius 1 centred at the origin (an icosahedron
//! subdivided [`SPHERE_SUBDIVISIONS`] times, 2,562 vertices, 5,120 triangles), every vertex exactly
//! on the unit sphere (to f32 rounding) with the exact radial normal `n = p / |p|`. A convex
//! mirror: no reflected ray ever hits it again, so every sample has k = 1.

use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;
use std::collections::HashMap;

/// Each subdivision splits every triangle into 4: 10 · 4ⁿ + 2 vertices.
pub const SPHERE_SUBDIVISIONS: u32 = 4;

/// The built-in sphere (see the module docs).
pub fn sphere() -> Mesh {
    icosphere(SPHERE_SUBDIVISIONS)
}

/// A unit icosphere with `subdivisions` levels, outward (counter-clockwise) winding.
pub fn icosphere(subdivisions: u32) -> Mesh {
    // Icosahedron: 12 vertices on three orthogonal golden rectangles
    let phi = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        [-1.0, phi, 0.0], [1.0, phi, 0.0], [-1.0, -phi, 0.0], [1.0, -phi, 0.0],
        [0.0, -1.0, phi], [0.0, 1.0, phi], [0.0, -1.0, -phi], [0.0, 1.0, -phi],
        [phi, 0.0, -1.0], [phi, 0.0, 1.0], [-phi, 0.0, -1.0], [-phi, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vec3::from_array(*p).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ];
    // Subdivide: split each edge at its midpoint, pushed out to the sphere
    for _ in 0..subdivisions {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<Vec3>| -> u32 {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push(((positions[a as usize] + positions[b as usize]) * 0.5).normalize());
                positions.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(triangles.len() * 4);
        for [a, b, c] in triangles {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    let normals = positions.iter().map(|p| p.normalize()).collect();
    Mesh::new("sphere", positions, Some(normals), triangles).expect("the built-in sphere is a valid mesh")
}
