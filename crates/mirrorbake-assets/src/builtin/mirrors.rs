//! Built-in flat mirrors with closed-form reflections, for the bounce tests of the bake and the
//! renderers.
//!
//! - `mirrors` ([`mirrors`]): two parallel facing squares of side 10, centred on the Y axis:
//!   the floor `y = 0`, x, z ∈ [−5, 5], normal +Y, and the ceiling `y = 1`, x, z ∈ [−5, 5],
//!   normal −Y. Each is a 2 × 2 grid of cells, 8 triangles and 9 vertices (floor first: vertices
//!   0–8 and triangles 0–7; then the ceiling). A ray between them at angle θ from the normal
//!   advances tan θ in x/z per bounce.
//! - `corner` ([`corner`]): a corner reflector, three mutually perpendicular squares of side 4
//!   meeting at the origin, all in the positive octant: x = 0 (y, z ∈ [0, 4], normal +X), y = 0
//!   (x, z ∈ [0, 4], normal +Y), z = 0 (x, y ∈ [0, 4], normal +Z), in that order. Each is a 4 × 4
//!   grid of unit cells, 32 triangles and 25 vertices (vertices along the shared edges are
//!   repeated, one per square, since their normals differ). A ray entering the corner that hits all
//!   three faces leaves along the exact reverse of its incoming direction.
//!
//! Every triangle is wound counter-clockwise seen from the side its normal points to; the normals
//! are given exactly (not computed).

use mirrorbake_core::glam::Vec3;
use mirrorbake_core::mesh::Mesh;

/// A square grid: `origin + i/cells · side · u + j/cells · side · v`, wound so that its
/// geometric normal is `normal` (= ±u × v).
struct Grid {
    origin: Vec3,
    u: Vec3,
    v: Vec3,
    side: f32,
    cells: u32,
    normal: Vec3,
}

fn push_grid(grid: &Grid, positions: &mut Vec<Vec3>, normals: &mut Vec<Vec3>, triangles: &mut Vec<[u32; 3]>) {
    let base = positions.len() as u32;
    let n = grid.cells;
    for j in 0..=n {
        for i in 0..=n {
            let (a, b) = (i as f32 / n as f32 * grid.side, j as f32 / n as f32 * grid.side);
            positions.push(grid.origin + grid.u * a + grid.v * b);
            normals.push(grid.normal);
        }
    }
    let flip = grid.u.cross(grid.v).dot(grid.normal) < 0.0;
    let at = |i: u32, j: u32| base + j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            let (p00, p10, p11, p01) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if flip {
                triangles.push([p00, p11, p10]);
                triangles.push([p00, p01, p11]);
            } else {
                triangles.push([p00, p10, p11]);
                triangles.push([p00, p11, p01]);
            }
        }
    }
}

fn build(name: &str, grids: &[Grid]) -> Mesh {
    let (mut positions, mut normals, mut triangles) = (Vec::new(), Vec::new(), Vec::new());
    for g in grids {
        push_grid(g, &mut positions, &mut normals, &mut triangles);
    }
    Mesh::new(name, positions, Some(normals), triangles).expect("built-in mirrors are valid meshes")
}

/// Two facing parallel mirrors at y = 0 (normal +Y) and y = 1 (normal −Y), side 10.
pub fn mirrors() -> Mesh {
    let origin = |y: f32| Vec3::new(-5.0, y, -5.0);
    build(
        "mirrors",
        &[
            Grid { origin: origin(0.0), u: Vec3::X, v: Vec3::Z, side: 10.0, cells: 2, normal: Vec3::Y },
            Grid { origin: origin(1.0), u: Vec3::X, v: Vec3::Z, side: 10.0, cells: 2, normal: Vec3::NEG_Y },
        ],
    )
}

/// A corner reflector: squares of side 4 on the x = 0, y = 0 and z = 0 planes, normals into the
/// positive octant.
pub fn corner() -> Mesh {
    let grid = |u: Vec3, v: Vec3, normal: Vec3| Grid { origin: Vec3::ZERO, u, v, side: 4.0, cells: 4, normal };
    build("corner", &[grid(Vec3::Y, Vec3::Z, Vec3::X), grid(Vec3::X, Vec3::Z, Vec3::Y), grid(Vec3::X, Vec3::Y, Vec3::Z)])
}
