"""Meshes: numpy -> Mesh -> numpy round trips, list-likes, trimesh, built-ins and files,
pickling (same fingerprint), read-only views."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import mirrorbake as mb

QUAD_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
QUAD_F = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def test01_arrays_round_trip_converted_once_to_float32() -> None:
    v = QUAD_V + 0.1  # not exactly representable: float64 -> float32 rounding
    m = mb.Mesh(v, QUAD_F)
    assert m.vertices.dtype == np.float32 and m.vertices.shape == (4, 3)
    np.testing.assert_array_equal(m.vertices, v.astype(np.float32))
    assert m.faces.dtype == np.uint32
    np.testing.assert_array_equal(m.faces, QUAD_F)
    # No normals given: smooth area-weighted ones, +Z for a quad wound counter-clockwise
    np.testing.assert_allclose(m.normals, np.tile([0, 0, 1], (4, 1)), atol=1e-7)
    assert (m.vertex_count, m.triangle_count, len(m)) == (4, 2, 4)


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.longdouble])
def test02_every_float_width_from_32_bits_is_accepted(dtype: type) -> None:
    m = mb.Mesh(QUAD_V.astype(dtype), QUAD_F.astype(np.uint16))
    np.testing.assert_array_equal(m.vertices, QUAD_V.astype(np.float32))


def test03_list_likes_and_strided_arrays() -> None:
    m = mb.Mesh(QUAD_V.tolist(), [tuple(f) for f in QUAD_F.tolist()])
    np.testing.assert_array_equal(m.vertices, QUAD_V)
    # A Fortran-ordered, sliced array reads as its values, not its memory
    wide = np.asfortranarray(np.hstack([QUAD_V, np.ones((4, 1))]))[:, :3]
    np.testing.assert_array_equal(mb.Mesh(wide, QUAD_F).vertices, QUAD_V)


def test04_given_normals_are_kept_bit_for_bit() -> None:
    n = np.tile(np.array([0.0, 0.6, 0.8], dtype=np.float32), (4, 1))
    m = mb.Mesh(QUAD_V, QUAD_F, n)
    np.testing.assert_array_equal(m.normals, n)
    # Not unit: normalised
    np.testing.assert_allclose(mb.Mesh(QUAD_V, QUAD_F, 2 * n).normals, n, atol=1e-7)


def test05_builtin_arrays_rebuild_the_same_mesh(teapot: mb.Mesh) -> None:
    assert teapot.vertex_count == 12_802
    again = mb.Mesh(teapot.vertices, teapot.faces, teapot.normals)
    assert again.fingerprint == teapot.fingerprint


def test06_views_are_read_only_and_keep_the_mesh_alive() -> None:
    v = mb.load_mesh("corner").vertices  # the Mesh is not referenced anywhere else
    assert not v.flags.writeable
    with pytest.raises(ValueError):
        v[0, 0] = 1.0
    assert np.isfinite(v).all()


def test07_pickle_keeps_the_fingerprint(teapot: mb.Mesh) -> None:
    back = pickle.loads(pickle.dumps(teapot))
    assert back.fingerprint == teapot.fingerprint and back.name == "teapot"


def test08_files_load_with_their_normals(tmp_path) -> None:
    obj = tmp_path / "quad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0.6 0.8\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n")
    m = mb.load_mesh(obj)
    assert m.vertex_count == 4 and m.name == str(obj)
    np.testing.assert_allclose(m.normals, np.tile([0, 0.6, 0.8], (4, 1)), atol=1e-7)


def test09_from_trimesh() -> None:
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.Trimesh(vertices=QUAD_V, faces=QUAD_F, process=False)
    m = mb.Mesh.from_trimesh(tm)
    np.testing.assert_array_equal(m.vertices, QUAD_V)
    np.testing.assert_array_equal(m.faces, QUAD_F)
    np.testing.assert_allclose(m.normals, np.tile([0, 0, 1], (4, 1)), atol=1e-7)
    # Normals trimesh was given are used
    n = np.tile([0.0, 0.6, 0.8], (4, 1))
    tm2 = trimesh.Trimesh(vertices=QUAD_V, faces=QUAD_F, vertex_normals=n, process=False)
    np.testing.assert_allclose(mb.Mesh.from_trimesh(tm2).normals, n, atol=1e-7)
    # The teapot through trimesh is the teapot
    t = mb.load_mesh("teapot")
    tt = trimesh.Trimesh(vertices=t.vertices, faces=t.faces, vertex_normals=t.normals, process=False)
    assert mb.Mesh.from_trimesh(tt).fingerprint == t.fingerprint


def test10_degenerate_triangles_are_dropped_and_counted() -> None:
    m = mb.Mesh(QUAD_V, np.vstack([QUAD_F, [[0, 0, 1], [0, 1, 1]]]))
    assert m.triangle_count == 2 and m.degenerate_dropped == 2
