"""Bad input of every kind raises the right exception with a message naming what is wrong,
and never crashes the interpreter."""

from __future__ import annotations

import numpy as np
import pytest

import mirrorbake as mb

V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float32)
F = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)


# Arrays of the wrong kind: TypeError


def test01_float16_vertices_are_refused() -> None:
    with pytest.raises(TypeError, match="float16"):
        mb.Mesh(V.astype(np.float16), F)
    with pytest.raises(TypeError, match="normals: float16"):
        mb.Mesh(V, F, np.ones((4, 3), dtype=np.float16))


def test02_integer_vertices_are_refused_as_a_likely_swap() -> None:
    with pytest.raises(TypeError, match=r"vertices must be a float array .*int64.*faces as vertices"):
        mb.Mesh(V.astype(np.int64), F)
    with pytest.raises(TypeError, match="bool"):
        mb.Mesh(V.astype(bool), F)


def test03_float_faces_are_refused() -> None:
    with pytest.raises(TypeError, match=r"faces must be an integer array .*float64"):
        mb.Mesh(V, F.astype(np.float64))
    with pytest.raises(TypeError, match="faces"):
        mb.Mesh(V, [[0.5, 1, 2]])


def test04_non_numeric_list_likes_are_refused() -> None:
    with pytest.raises(TypeError, match="vertices: cannot convert"):
        mb.Mesh([["a", "b", "c"]] * 3, [[0, 1, 2]])
    with pytest.raises(TypeError, match="vertices: cannot convert"):
        mb.Mesh([[0, 0, 0], [1, 0]], [[0, 1, 2]])  # ragged


# Bad shapes and values: ValueError naming the element


def test05_wrong_shapes() -> None:
    with pytest.raises(ValueError, match=r"vertices must have shape \(N, 3\), got \[4, 2\]"):
        mb.Mesh(V[:, :2], F)
    with pytest.raises(ValueError, match=r"faces must have shape \(M, 3\), got \[2, 4\]"):
        mb.Mesh(V, np.hstack([F, F[:, :1]]))
    with pytest.raises(ValueError, match=r"vertices must have shape \(N, 3\), got \[12\]"):
        mb.Mesh(V.ravel(), F)
    with pytest.raises(ValueError, match="3 normals for 4 positions"):
        mb.Mesh(V, F, V[:3])


def test06_nan_and_inf() -> None:
    bad = V.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"vertex 2 has a non-finite coordinate"):
        mb.Mesh(bad, F)
    bad[2, 1] = np.inf
    with pytest.raises(ValueError, match="vertex 2"):
        mb.Mesh(bad, F)
    with pytest.raises(ValueError, match="normal 0 is not finite or has zero length"):
        mb.Mesh(V, F, np.zeros((4, 3)))


def test07_indices_out_of_range() -> None:
    with pytest.raises(ValueError, match="triangle 1 refers to vertex 4, but there are only 4 vertices"):
        mb.Mesh(V, [[0, 1, 2], [0, 2, 4]])
    with pytest.raises(ValueError, match="triangle 0 refers to vertex -1"):
        mb.Mesh(V, [[0, 1, -1]])
    with pytest.raises(ValueError, match="refers to vertex 4294967296"):
        mb.Mesh(V, np.array([[0, 1, 2**32]], dtype=np.uint64))


def test08_empty_meshes() -> None:
    with pytest.raises(ValueError, match="no triangles"):
        mb.Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=int))
    with pytest.raises(ValueError, match="no triangles"):
        mb.Mesh([], [])
    with pytest.raises(ValueError, match=r"no triangles \(1 were all degenerate\)"):
        mb.Mesh(V, [[0, 1, 1]])


# Files: FileNotFoundError / OSError; corrupt tables: TableError (a ValueError)


def test09_missing_files(tmp_path) -> None:
    missing = tmp_path / "nope.obj"
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        mb.load_mesh(missing)
    with pytest.raises(FileNotFoundError, match="no such file and no built-in"):
        mb.load_mesh("teapott")
    with pytest.raises(FileNotFoundError, match="nope.mbt"):
        mb.Table.load(tmp_path / "nope.mbt")
    with pytest.raises(FileNotFoundError, match="nope.exr"):
        mb.load_env(tmp_path / "nope.exr")
    with pytest.raises(FileNotFoundError):
        mb.read_image(tmp_path / "nope.png")
    with pytest.raises(OSError, match="cannot write"):
        mb.Table.from_bytes(mb.bake(mb.load_mesh("corner"), samples="coarse", progress=False).to_bytes()).save(tmp_path / "no" / "dir" / "t.mbt")


def test10_malformed_files(tmp_path) -> None:
    obj = tmp_path / "bad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    with pytest.raises(ValueError, match="bad.obj"):
        mb.load_mesh(obj)
    with pytest.raises(ValueError, match="unknown file type"):
        mb.load_mesh(tmp_path / "mesh.xyz")


@pytest.fixture(scope="module")
def corner_bytes() -> bytes:
    return mb.bake(mb.load_mesh("corner"), samples="coarse", progress=False).to_bytes()


def test11_corrupt_tables(tmp_path, corner_bytes: bytes) -> None:
    p = tmp_path / "t.mbt"
    flipped = bytearray(corner_bytes)
    flipped[120] ^= 0xFF
    p.write_bytes(bytes(flipped))
    with pytest.raises(mb.TableError, match=r"t\.mbt: checksum mismatch .* the file is corrupt"):
        mb.Table.load(p)
    p.write_bytes(corner_bytes[:-10])
    with pytest.raises(mb.TableError, match="truncated"):
        mb.Table.load(p)
    p.write_bytes(b"PK\x03\x04 not a table at all, but long enough to have a header" * 3)
    with pytest.raises(mb.TableError, match="not a mirrorbake table"):
        mb.Table.load(p)
    with pytest.raises(ValueError, match="checksum"):  # TableError is a ValueError
        mb.Table.from_bytes(bytes(flipped), name="flipped")
    assert issubclass(mb.TableError, ValueError)


def test12_a_table_for_another_mesh_is_refused(corner_bytes: bytes) -> None:
    table = mb.Table.from_bytes(corner_bytes, name="corner.mbt")
    with pytest.raises(mb.TableError, match="corner.mbt was baked from another mesh"):
        mb.render(mb.load_mesh("sphere"), table, mode="table-pixel", size=(8, 8), spp=1)


def test13_bad_bake_and_render_options() -> None:
    m = mb.load_mesh("corner")
    with pytest.raises(ValueError, match="preset 'fast'"):
        mb.bake(m, preset="fast", progress=False)
    with pytest.raises(ValueError, match="K must lie in 1..=255"):
        mb.bake(m, max_bounces=0, progress=False)
    with pytest.raises(ValueError, match="latlong"):
        mb.bake(m, samples="bogus", progress=False)
    with pytest.raises(ValueError, match="unknown encoding part 'lz4'"):
        mb.bake(m, encoding="sparse+lz4", progress=False)
    with pytest.raises(ValueError, match="empty"):
        mb.bake(m, vertices=range(5, 5), progress=False)
    with pytest.raises(ValueError, match="only 75 vertices"):
        mb.bake(m, vertices=(0, 76), progress=False)
    with pytest.raises(ValueError, match="step 1"):
        mb.bake(m, vertices=range(0, 10, 2), progress=False)
    with pytest.raises(ValueError, match="unknown mode 'mirror'"):
        mb.render(m, mode="mirror")
    with pytest.raises(ValueError, match="needs a baked table"):
        mb.render(m, mode="table-pixel", size=(8, 8))
    with pytest.raises(ValueError, match="spp"):
        mb.render(m, mode="envmap", size=(8, 8), spp=0)
    with pytest.raises(ValueError, match="size 0x8"):
        mb.render(m, mode="envmap", size=(0, 8))
    with pytest.raises(ValueError, match="origin equals its target"):
        mb.Camera((1, 2, 3), (1, 2, 3))
    with pytest.raises(ValueError, match="field of view"):
        mb.Camera((0, 0, 5), fov=180)
    with pytest.raises(ValueError, match="width = 2 × height"):
        mb.EnvMap(np.ones((4, 4, 3), dtype=np.float32))
    with pytest.raises(ValueError, match=r"\(H, 2H, 3\)"):
        mb.EnvMap(np.ones((4, 8), dtype=np.float32))
    with pytest.raises(ValueError, match="sizes differ|size"):
        mb.compare(np.zeros((4, 4, 3)), np.zeros((4, 5, 3)))
    with pytest.raises(ValueError, match="mask"):
        mb.compare(np.zeros((4, 4, 3)), np.zeros((4, 4, 3)), mask=np.ones(16))


def test14_bounce_count_must_match_the_table(corner_bytes: bytes) -> None:
    table = mb.Table.from_bytes(corner_bytes, name="corner.mbt")
    with pytest.raises(ValueError, match="baked with K = 8, but the render asks for K = 4"):
        mb.render(mb.load_mesh("corner"), table, max_bounces=4, size=(8, 8), spp=1)
