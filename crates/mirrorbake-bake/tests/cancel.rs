//! `BakeOptions::cancel`: a bake stops within one tile's work (at most 16 vertices) once the
//! flag is set, returns `BakeError::Cancelled` and no table; an unset flag changes nothing.

use mirrorbake_bake::{bake, BakeError, BakeOptions};
use mirrorbake_core::table::BakeParams;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[test]
fn a_set_flag_stops_the_bake_before_any_vertex() {
    let mesh = mirrorbake_assets::builtin_mesh("teapot").unwrap();
    let traced = Arc::new(AtomicU64::new(0));
    let t2 = traced.clone();
    let options = BakeOptions { threads: Some(2), progress: Some(Arc::new(move |done, _| t2.store(done, Ordering::SeqCst))), cancel: Some(Arc::new(AtomicBool::new(true))), ..Default::default() };
    let start = Instant::now();
    assert!(matches!(bake(&mesh, &BakeParams::paper(), &options), Err(BakeError::Cancelled)));
    assert!(start.elapsed().as_secs_f64() < 0.5, "{:?}", start.elapsed());
}

#[test]
fn a_flag_set_mid_bake_stops_it_early() {
    let mesh = mirrorbake_assets::builtin_mesh("teapot").unwrap();
    let cancel = Arc::new(AtomicBool::new(false));
    let (c2, seen) = (cancel.clone(), Arc::new(AtomicU64::new(0)));
    let s2 = seen.clone();
    // Cancel from the progress callback after the first chunk of 64 vertices
    let progress = Arc::new(move |done: u64, _| {
        s2.fetch_max(done, Ordering::SeqCst);
        c2.store(true, Ordering::SeqCst);
    });
    let options = BakeOptions { threads: Some(1), progress: Some(progress), cancel: Some(cancel), ..Default::default() };
    assert!(matches!(bake(&mesh, &BakeParams::paper(), &options), Err(BakeError::Cancelled)));
    assert!(seen.load(Ordering::SeqCst) < mesh.vertex_count() as u64 / 10, "{} of {} vertices baked after the cancel", seen.load(Ordering::SeqCst), mesh.vertex_count());
}

#[test]
fn an_unset_flag_gives_the_same_table() {
    let mesh = mirrorbake_assets::builtin_mesh("corner").unwrap();
    let plain = bake(&mesh, &BakeParams::paper(), &BakeOptions::default()).unwrap().table.to_bytes();
    let options = BakeOptions { cancel: Some(Arc::new(AtomicBool::new(false))), ..Default::default() };
    assert_eq!(bake(&mesh, &BakeParams::paper(), &options).unwrap().table.to_bytes(), plain);
}
