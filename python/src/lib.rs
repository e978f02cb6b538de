//! `mirrorbake._mirrorbake`: the native module of the `mirrorbake` Python package, a thin
//! layer over the mirrorbake crates (PyO3 + numpy). The public names are re-exported and
//! documented in `python/mirrorbake/__init__.py`; the stubs are `_mirrorbake.pyi`.
//!
//! Built by maturin with the `extension` feature. Without it (a plain `cargo build
//! --workspace`) this is an empty library, so the workspace needs no Python to build.

#[cfg(feature = "extension")]
mod arrays;
#[cfg(feature = "extension")]
mod errors;
#[cfg(feature = "extension")]
mod mesh;
#[cfg(feature = "extension")]
mod render;
#[cfg(feature = "extension")]
mod table;

#[cfg(feature = "extension")]
#[pyo3::pymodule]
mod _mirrorbake {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::errors::TableError;
    #[pymodule_export]
    use crate::mesh::{load_mesh, PyMesh};
    #[pymodule_export]
    use crate::render::{compare, load_env, read_image, render, write_image, PyCamera, PyEnvMap, PyScene};
    #[pymodule_export]
    use crate::table::{_table_from_pickle, bake, PyTable};

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("BUILTIN_MESHES", mirrorbake_assets::BUILTIN_MESHES.to_vec())?;
        m.add("BUILTIN_ENVS", mirrorbake_assets::BUILTIN_ENVS.to_vec())?;
        m.add("MODES", mirrorbake_core::mode::Mode::ALL.map(|m| m.name()).to_vec())?;
        // The pickle helper is private: keep it out of `__all__` (and the stubs' public names).
        let all: Vec<String> = m.getattr("__all__")?.extract()?;
        let public: Vec<String> = all.into_iter().filter(|n| !n.starts_with('_') || n.starts_with("__")).collect();
        m.setattr("__all__", public)?;
        Ok(())
    }
}
