//! The viewer's drop-to-bake (`viewer::DropBake`): a dropped file is read by the loader, baked on
//! the viewer's device on a thread of its own with progress, and handed back with the table
//! `mirrorbake_gpu::bake` gives for it; a file the loader refuses is a message naming it.
#![cfg(feature = "viewer")]

mod common;

use mirrorbake_bake::BakeOptions;
use mirrorbake_core::table::BakeParams;
use mirrorbake_gpu::viewer::{DropBake, MeshLoader};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn loader() -> MeshLoader {
    MeshLoader(Arc::new(|p: &Path| mirrorbake_assets::load_mesh(&p.to_string_lossy()).map_err(|e| e.to_string())))
}

#[test]
fn a_dropped_obj_is_baked_on_the_gpu_with_progress() {
    let Some(ctx) = common::context_or_skip("a_dropped_obj_is_baked_on_the_gpu_with_progress") else {
        return;
    };
    // A closed box that reflects nothing of itself and an open corner that does: an OBJ file
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("corner.obj");
    let corner = mirrorbake_assets::load_mesh("corner").unwrap();
    let mut obj = String::new();
    for (p, n) in corner.positions().iter().zip(corner.normals()) {
        obj += &format!("v {} {} {}\nvn {} {} {}\n", p.x, p.y, p.z, n.x, n.y, n.z);
    }
    for t in corner.triangles() {
        obj += &format!("f {0}//{0} {1}//{1} {2}//{2}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(&path, obj).unwrap();

    let params = BakeParams::try_new("coarse", 8).unwrap();
    let bake = DropBake::start(&ctx, &path, &loader(), params).unwrap();
    assert_eq!(bake.vertices as usize, corner.vertex_count());
    assert!(bake.status().contains("baking") && bake.status().contains('%'), "{}", bake.status());
    let start = Instant::now();
    let baked = loop {
        if let Some(r) = bake.poll() {
            break r.unwrap();
        }
        assert!(start.elapsed() < Duration::from_secs(300), "the drop bake did not finish");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(bake.done(), bake.vertices);
    // The table the GPU bake gives the same file, bit for bit (one device, one shader)
    let mesh = mirrorbake_assets::load_mesh(&path.to_string_lossy()).unwrap();
    let direct = mirrorbake_gpu::bake::bake(&ctx, &mesh, &params, &BakeOptions::default()).unwrap().table;
    assert_eq!(baked.mesh.fingerprint(), mesh.fingerprint());
    assert!(baked.table.k == direct.k && baked.table.exit == direct.exit);
    assert!(baked.table.k.iter().any(|&k| k >= 2), "the corner reflects itself");
    assert_eq!(baked.report.vertices, mesh.vertex_count());
}

#[test]
fn a_file_the_loader_refuses_is_a_message_naming_it() {
    let Some(ctx) = common::context_or_skip("a_file_the_loader_refuses_is_a_message_naming_it") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.obj");
    std::fs::write(&path, "v 0 0 0\nf 1 2 3\n").unwrap();
    let err = DropBake::start(&ctx, &path, &loader(), BakeParams::paper()).err().expect("refused");
    assert!(err.contains("broken.obj"), "{err}");
}
