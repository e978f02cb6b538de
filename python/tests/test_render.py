"""Rendering: the image of a view is the CLI's image of the same view (the same EXR bytes) in
every mode; numpy environment maps; the camera conventions; compare and images match the
CLI's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import mirrorbake as mb
from conftest import VIEW, view_args


@pytest.fixture(scope="module")
def teapot_table_file(cli, tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("t") / "teapot-coarse.mbt"
    cli("bake", "teapot", "--samples", "coarse", "-o", str(p))
    return p


@pytest.mark.parametrize("mode", ["envmap", "table-vertex", "table-pixel", "raytrace", "hybrid"])
def test01_images_are_the_cli_images_byte_for_byte(cli, tmp_path: Path, teapot: mb.Mesh, teapot_table_file: Path, mode: str) -> None:
    cli_exr = tmp_path / "cli.exr"
    cli("render", "teapot", "--mode", mode, "--table", str(teapot_table_file), "--env", "studio", *view_args(), "-o", str(cli_exr))
    table = mb.Table.load(teapot_table_file)
    image = mb.render(teapot, table, env="studio", mode=mode, **VIEW)
    assert image.shape == (48, 64, 3) and image.dtype == np.float32
    py_exr = tmp_path / "py.exr"
    mb.write_image(py_exr, image)
    assert py_exr.read_bytes() == cli_exr.read_bytes()
    np.testing.assert_array_equal(mb.read_image(cli_exr), image)


def test02_png_and_default_framing_match_the_cli(cli, tmp_path: Path, corner: mb.Mesh) -> None:
    # No camera: both frame the mesh automatically; PNG tone-mapped at an exposure
    cli("render", "corner", "--mode", "raytrace", "--size", "40x30", "--spp", "4", "--exposure", "-1", "-o", str(tmp_path / "cli.png"))
    image = mb.render(corner, mode="raytrace", size=(40, 30), spp=4)
    mb.write_image(tmp_path / "py.png", image, exposure=-1.0)
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "cli.png").read_bytes()
    # render(exposure=e) scales the linear image by 2^e: the same PNG at exposure 0
    mb.write_image(tmp_path / "py2.png", mb.render(corner, mode="raytrace", size=(40, 30), spp=4, exposure=-1.0))
    assert (tmp_path / "py2.png").read_bytes() == (tmp_path / "cli.png").read_bytes()
    assert mb.Camera.auto(corner) == mb.Camera.auto(corner, fov=35.0)


def test03_compare_gives_the_cli_metrics(cli, tmp_path: Path, teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    a = mb.render(teapot, teapot_coarse, mode="table-pixel", **VIEW)
    b = mb.render(teapot, mode="raytrace", **VIEW)
    mask = (b.sum(axis=2) > 0).astype(np.float32)  # any weights in [0, 1]
    mb.write_image(tmp_path / "a.exr", a)
    mb.write_image(tmp_path / "b.exr", b)
    ours = mb.compare(a, b)
    theirs = json.loads(cli("compare", str(tmp_path / "a.exr"), str(tmp_path / "b.exr")).stdout)
    assert ours == theirs
    assert 15 < ours["psnr_db"] < 60 and 0 < ours["flip"] < 0.5
    # Files work as well as arrays, and a mask weighs the masked metrics
    assert mb.compare(tmp_path / "a.exr", str(tmp_path / "b.exr")) == ours
    masked = mb.compare(a, b, mask=mask)
    assert masked["psnr_masked_db"] is not None and masked["psnr_db"] == ours["psnr_db"]
    assert mb.compare(a, a)["psnr_db"] == 100.0


def test04_numpy_environment_maps(teapot: mb.Mesh) -> None:
    city = mb.load_env("city")
    assert city.pixels.shape == (city.height, city.width, 3) and city.width == 2 * city.height
    assert not city.pixels.flags.writeable
    by_name = mb.render(teapot, mode="envmap", env="city", **VIEW)
    # The same texels as an EnvMap, as a plain float64 array: the same image
    np.testing.assert_array_equal(mb.render(teapot, mode="envmap", env=mb.EnvMap(city.pixels), **VIEW), by_name)
    np.testing.assert_array_equal(mb.render(teapot, mode="envmap", env=city.pixels.astype(np.float64), **VIEW), by_name)
    # A constant white sky: a perfect mirror under it (one reflection) is white everywhere
    np.testing.assert_allclose(mb.render(teapot, mode="envmap", env=np.ones((8, 16, 3)), **VIEW), 1.0, atol=1e-6)


def test05_the_environment_convention(tmp_path: Path) -> None:
    # u = 0.25 is +X, the centre +Z, the top row +Y (SPEC "Environment map")
    h = 64
    px = np.zeros((h, 2 * h, 3), dtype=np.float32)
    px[:, :, 0] = (np.arange(2 * h) + 0.5) / (2 * h)  # red = u
    px[:, :, 1] = ((np.arange(h) + 0.5) / h)[:, None]  # green = v
    env = mb.EnvMap(px)
    uv = env.radiance([[1, 0, 0], [0, 0, 1], [0, 0.999, 0.0447]])
    np.testing.assert_allclose(uv[0, :2], [0.25, 0.5], atol=1e-2)
    np.testing.assert_allclose(uv[1, :2], [0.5, 0.5], atol=1e-2)
    assert uv[2, 1] < 0.03


def test06_camera_convention_x_is_on_the_right() -> None:
    # A triangle at +X facing +Z, seen from +Z. The environment is lit where z > 0 (u in
    # [0.25, 0.75]) and dark where z < 0: the background (rays toward -Z) is dark, the mirror
    # (reflecting back toward +Z) lit, and it must be on the right half of the image.
    v = np.array([[0.3, -0.3, 0], [0.9, -0.3, 0], [0.6, 0.3, 0]], dtype=np.float32)
    mesh = mb.Mesh(v, [[0, 1, 2]])
    sky = np.zeros((8, 16, 3), dtype=np.float32)
    sky[:, 4:12] = 1.0
    cam = mb.Camera((0, 0, 3), (0, 0, 0), (0, 1, 0), fov=40)
    img = mb.render(mesh, env=sky, mode="envmap", camera=cam, size=(64, 32), spp=1)
    lit = img[..., 0] > 0.5
    assert lit[:, 32:].sum() > 20 and lit[:, :32].sum() == 0
    # and in the upper and lower halves alike (the triangle straddles y = 0)
    assert lit[:16].any() and lit[16:].any()
    assert cam.origin == (0.0, 0.0, 3.0) and cam.fov == 40.0


def test07_render_options(teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    img = mb.render(teapot, teapot_coarse, mode="hybrid", size=(32, 16), spp=1, threads=1)
    assert img.shape == (16, 32, 3) and img.flags.writeable and np.isfinite(img).all()
    # The table's K is the default; env rotation moves the environment
    a = mb.render(teapot, mode="envmap", size=(32, 16), spp=1)
    b = mb.render(teapot, mode="envmap", size=(32, 16), spp=1, env_rotate=90.0)
    assert not np.array_equal(a, b)
    # A flags table drives hybrid only
    flags = mb.bake(teapot, preset="flags", samples="coarse", progress=False)
    assert flags.is_flag_only and flags.encoding == "dense+latlong16+zstd+flag-only"
    np.testing.assert_array_equal(mb.render(teapot, flags, mode="hybrid", **VIEW), mb.render(teapot, teapot_coarse, mode="hybrid", **VIEW))
    with pytest.raises(ValueError, match="flag-only"):
        mb.render(teapot, flags, mode="table-pixel", size=(8, 8), spp=1)


def test08_a_scene_renders_what_render_renders(teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    scene = mb.Scene(teapot, teapot_coarse, env="studio")
    for mode in ["table-pixel", "hybrid", "raytrace"]:
        np.testing.assert_array_equal(scene.render(mode, **VIEW), mb.render(teapot, teapot_coarse, env="studio", mode=mode, **VIEW))
    # Turntable: the same scene, many cameras
    frames = [scene.render(camera=mb.Camera((4 * np.sin(a), 1.5, 4 * np.cos(a))), size=(16, 16), spp=1) for a in np.linspace(0, 2 * np.pi, 4, endpoint=False)]
    assert len({f.tobytes() for f in frames}) == 4
    assert "teapot" in repr(scene)
    with pytest.raises(mb.TableError, match="another mesh"):
        mb.Scene(mb.load_mesh("corner"), teapot_coarse)
    with pytest.raises(ValueError, match="needs a baked table"):
        mb.Scene(teapot).render("table-pixel", size=(8, 8))


def test09_metals_render_as_the_cli(cli, tmp_path: Path, corner: mb.Mesh) -> None:
    # metal="gold" is `render --metal gold`, and (eta, k) of gold is gold; Scene.render takes it
    # per call; bad metals are ValueErrors naming the presets or the channel
    out = tmp_path / "gold.exr"
    cli("render", "corner", "--mode", "raytrace", "--metal", "gold", "--size", "24x16", "--spp", "1", "-o", str(out))
    gold = mb.render(corner, mode="raytrace", size=(24, 16), spp=1, metal="gold")
    np.testing.assert_array_equal(gold, mb.read_image(out))
    eta_k = ((0.183, 0.421, 1.373), (3.424, 2.346, 1.770))
    np.testing.assert_array_equal(gold, mb.render(corner, mode="raytrace", size=(24, 16), spp=1, metal=eta_k))
    scene = mb.Scene(corner)
    mirror = scene.render("envmap", size=(24, 16), spp=1)
    np.testing.assert_array_equal(mirror, mb.render(corner, mode="envmap", size=(24, 16), spp=1))
    copper = scene.render("envmap", size=(24, 16), spp=1, metal="copper")
    assert (copper <= mirror + 1e-6).all() and (copper < mirror - 1e-4).any()
    with pytest.raises(ValueError, match="gold, copper"):
        mb.render(corner, mode="envmap", size=(8, 8), metal="brass")
    with pytest.raises(ValueError, match="green"):
        mb.render(corner, mode="envmap", size=(8, 8), metal=((1, -1, 1), (1, 1, 1)))
