//! The direction masks against brute force: rays from random points of every triangle side (on
//! T lifted by the tracer's offset, as the renderers start them) in random directions above it;
//! every ray that hits the mesh must have its cell set. And the masks must clear a real share of
//! cells, or the property would hold vacuously.

use mirrorbake_bake::visibility::direction_masks;
use mirrorbake_bake::{Bvh, Tracer};
use mirrorbake_core::visibility::triangle_frame;

/// xorshift: a fixed sequence, so a failure reproduces.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

#[test]
fn every_ray_that_hits_the_mesh_lies_in_a_set_cell() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for name in ["corner", "mirrors", "sphere"] {
        let mesh = mirrorbake_assets::builtin_mesh(name).unwrap();
        let bvh = Bvh::build(&mesh);
        let masks = direction_masks(&mesh, &bvh, mirrorbake_core::table::DEFAULT_OFFSET_SCALE);
        let tracer = Tracer::new(&mesh, &bvh);
        let (mut hits, mut rays, mut clear) = (0u64, 0u64, 0u64);
        for t in 0..mesh.triangles().len() {
            let p = mesh.triangles()[t].map(|i| mesh.positions()[i as usize]);
            for side in 0..2 {
                let Some((x, y, z)) = triangle_frame(&mesh, t, side) else { continue };
                for _ in 0..64 {
                    let (mut a, mut b) = (rng.next(), rng.next());
                    if a + b > 1.0 {
                        (a, b) = (1.0 - a, 1.0 - b);
                    }
                    let o = p[0] + (p[1] - p[0]) * a + (p[2] - p[0]) * b + tracer.offset * z;
                    // Uniform over the hemisphere, and a share of nearly grazing directions
                    let (u, phi) = (if rng.next() < 0.3 { 0.02 * rng.next() } else { rng.next() }, rng.next() * std::f32::consts::TAU);
                    let s = (1.0 - u * u).max(0.0).sqrt();
                    let r = (x * (s * phi.cos()) + y * (s * phi.sin()) + z * u).normalize();
                    rays += 1;
                    let may = masks.may_hit(&mesh, t, side, r);
                    clear += u64::from(!may);
                    if bvh.intersect(o, r, f32::INFINITY).is_some() {
                        hits += 1;
                        assert!(may, "{name}: triangle {t} side {side}: a ray from {o} along {r} hits the mesh, but its cell is clear");
                    }
                }
            }
        }
        eprintln!("{name}: {rays} rays, {hits} hit the mesh, {clear} in clear cells");
        assert!(hits > 0 || name == "sphere", "{name}: the test needs rays that hit");
        assert!(clear > rays / 10, "{name}: the masks must clear some directions ({clear} of {rays})");
    }
}
