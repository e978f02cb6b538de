//! Every assembled WGSL module parses and validates with naga, with no device (wgpu's
//! `naga/tests/example_wgsl.rs`): shader bugs fail here on any machine.

use mirrorbake_gpu::shaders;

#[test]
fn every_wgsl_module_parses_and_validates() {
    let mut failures = Vec::new();
    for source in shaders::ALL {
        let module = match naga::front::wgsl::parse_str(source.wgsl) {
            Ok(m) => m,
            Err(e) => {
                failures.push(format!("{}: parse error:\n{}", source.name, e.emit_to_string(source.wgsl)));
                continue;
            }
        };
        let mut validator = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default());
        if let Err(e) = validator.validate(&module) {
            failures.push(format!("{}: validation error:\n{}", source.name, e.emit_to_string(source.wgsl)));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_module_has_its_entry_points() {
    let expect: &[(&str, &[&str])] = &[
        ("background", &["vs_background", "fs_background"]),
        ("envmap", &["vs_mesh", "fs_envmap"]),
        ("vertex_radiance", &["cs_vertex_radiance"]),
        ("table_vertex", &["vs_mesh", "fs_table_vertex"]),
        ("table_pixel", &["vs_mesh", "fs_table_pixel"]),
        ("hybrid", &["vs_mesh", "fs_hybrid"]),
        ("accumulate", &["cs_accumulate"]),
        ("lookup_probe", &["cs_probe"]),
    ];
    for (name, entries) in expect {
        let source = shaders::ALL.iter().find(|s| s.name == *name).expect(name);
        let module = naga::front::wgsl::parse_str(source.wgsl).unwrap();
        for e in *entries {
            assert!(module.entry_points.iter().any(|ep| ep.name == *e), "{name} lacks {e}");
        }
    }
}
