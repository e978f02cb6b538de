//! The WGSL lookup (`table_lookup.wgsl`, run by a compute pass) against the core's
//! `BakedMesh::lookup_with_k1` on many random (vertex, wo) pairs: the same groups (k, W_g, d_g)
//! within 1e-4 and the same radiance. The real-bake version is in
//! `render_matches_cpu_renderer.rs` (`real_table_lookup_matches_the_core`).

mod common;

use mirrorbake_core::table::BakedMesh;

#[test]
fn wgsl_lookup_forms_the_same_groups_as_the_core() {
    let mesh = common::two_spheres();
    let table = common::synthetic_table(&mesh);
    let env = common::test_env(256);
    let Some(renderer) = common::renderer_or_skip("wgsl_lookup_forms_the_same_groups_as_the_core", &mesh, Some(&table), &env) else {
        return;
    };
    let baked = BakedMesh::new(mesh.clone(), table, "synthetic").expect("table fits mesh");
    let stats = common::compare_lookups(&renderer, &baked, &env, 20_000, 0x9e37_79b9_7f4a_7c15);
    println!("synthetic table: {stats}");
    assert!(stats.multi_group > 1000, "the synthetic table should give many multi-group lookups: {stats}");
    assert!(stats.failures.is_empty(), "{} mismatches, first: {:#?}", stats.failures.len(), &stats.failures[..stats.failures.len().min(10)]);
    // Radiance: the GPU's bilinear texture filtering vs the CPU's; lavapipe gives ~1e-5
    assert!(stats.worst_radiance < 2e-3, "{stats}");
}
