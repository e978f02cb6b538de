"""Bakes and tables: a Python bake is the CLI's bake byte for byte (every preset, any thread
count); save/load, bytes and pickle round trips; the numpy views; the report; shards merged
(in Python or by the CLI) are the whole bake; progress, Ctrl-C and the GIL."""

from __future__ import annotations

import os
import pickle
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import mirrorbake as mb


@pytest.mark.parametrize("preset", ["compact", "paper", "flags"])
def test01_python_bake_is_the_cli_bake_byte_for_byte(cli, tmp_path: Path, teapot: mb.Mesh, preset: str) -> None:
    out = tmp_path / f"cli-{preset}.mbt"
    cli("bake", "teapot", "--samples", "coarse", "--preset", preset, "-o", str(out))
    table = mb.bake(teapot, preset=preset, samples="coarse", threads=1, progress=False)
    assert table.to_bytes() == out.read_bytes()
    table.save(tmp_path / "py.mbt")
    assert (tmp_path / "py.mbt").read_bytes() == out.read_bytes()
    assert table.nbytes == out.stat().st_size


def test02_paper_samples_on_the_corner_match_the_cli(cli, tmp_path: Path, corner: mb.Mesh) -> None:
    out = tmp_path / "corner.mbt"
    cli("bake", "corner", "-K", "5", "-o", str(out))
    assert mb.bake(corner, max_bounces=5, progress=False).to_bytes() == out.read_bytes()


def test03_save_load_bytes_and_pickle_round_trip(tmp_path: Path, teapot_coarse: mb.Table) -> None:
    p = tmp_path / "t.mbt"
    teapot_coarse.save(p)
    back = mb.Table.load(p)
    assert back == teapot_coarse and back.source == str(p)
    assert mb.Table.from_bytes(teapot_coarse.to_bytes()) == teapot_coarse
    pickled = pickle.loads(pickle.dumps(teapot_coarse))
    assert pickled == teapot_coarse and pickled.report == teapot_coarse.report
    assert back.report is None  # a loaded table has no bake report


def test04_k_and_exit_are_read_only_views_per_vertex_and_sample(teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    t = teapot_coarse
    assert t.k.shape == t.exit.shape == (teapot.vertex_count, 65) == (t.mesh_vertex_count, t.sample_count)
    assert t.k.dtype == np.uint8 and t.exit.dtype == np.uint16
    assert not t.k.flags.writeable and not t.k.flags.owndata
    with pytest.raises(ValueError):
        t.k[0, 0] = 3
    # k: 1..K or 0 (trapped); exits only where k >= 2, inside the grid
    assert t.k.max() <= t.max_bounces == 8
    assert (t.exit[t.k < 2] == 0).all()
    dirs = t.exit_directions()
    assert dirs.shape == (32_514, 3)
    np.testing.assert_allclose(np.linalg.norm(dirs[t.exit[t.k >= 2]], axis=1), 1, atol=1e-5)
    # The histogram agrees with the view
    hist = t.k_histogram()
    assert hist == [int((t.k == k).sum()) for k in range(9)]
    assert hist == t.report["k_histogram"]


def test05_report(teapot_coarse: mb.Table) -> None:
    r = teapot_coarse.report
    assert r is not None
    assert r["vertices"] == 12_802 and r["samples_per_vertex"] == 65
    assert r["rays_per_sec"] > 0 and r["rays_traced"] == teapot_coarse.rays_traced
    assert r["table_bytes"] == teapot_coarse.nbytes
    assert 0 < r["self_reflecting_share"] < 0.5
    assert "shard" not in r


def test06_shards_merge_into_the_whole_bake(tmp_path: Path, teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    n = teapot.vertex_count
    for cuts in ([0, n // 2, n], [0, 1, 4097, n - 1, n], [0, 63, 64, 10_000, n]):
        shards = [mb.bake(teapot, samples="coarse", vertices=range(a, b), threads=t, progress=False) for (a, b), t in zip(zip(cuts, cuts[1:]), [1, 2, 1, 2])]
        for s, (a, b) in zip(shards, zip(cuts, cuts[1:])):
            assert s.is_shard and s.vertices == range(a, b) and s.k.shape == (b - a, 65)
            assert s.report is not None and s.report["shard"] == [a, b]
        merged = mb.Table.merge(reversed(shards))
        assert not merged.is_shard and merged.vertices == range(0, n)
        assert merged.to_bytes() == teapot_coarse.to_bytes(), f"cuts {cuts}"
    # Shards survive files and pickles as shards
    p = tmp_path / "s.mbt"
    shards[1].save(p)
    assert mb.Table.load(p) == shards[1] == pickle.loads(pickle.dumps(shards[1]))


def test07_python_shards_merge_with_the_cli(cli, tmp_path: Path, teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    # Two shards from Python, one from the CLI, merged by the CLI: the whole bake
    n = teapot.vertex_count
    mb.bake(teapot, samples="coarse", vertices=(0, 3000), progress=False).save(tmp_path / "a.mbt")
    mb.bake(teapot, samples="coarse", vertices=(3000, 9000), progress=False).save(tmp_path / "b.mbt")
    cli("bake", "teapot", "--samples", "coarse", "--vertices", f"9000..{n}", "-o", str(tmp_path / "c.mbt"))
    cli("merge", str(tmp_path / "c.mbt"), str(tmp_path / "a.mbt"), str(tmp_path / "b.mbt"), "-o", str(tmp_path / "all.mbt"))
    assert (tmp_path / "all.mbt").read_bytes() == teapot_coarse.to_bytes()
    # And the CLI's shard reads in Python
    assert mb.Table.load(tmp_path / "c.mbt").vertices == range(9000, n)
    # The CLI refuses to render a shard, naming it and saying to merge
    out = cli("render", "teapot", "--table", str(tmp_path / "c.mbt"), "--size", "8x8", "-o", str(tmp_path / "x.png"), check=False)
    assert out.returncode != 0 and "c.mbt: a shard (vertices 9000..12802 of 12802)" in out.stderr and "merge" in out.stderr


def test08_bad_sets_of_shards_are_refused(teapot: mb.Mesh, corner: mb.Mesh, teapot_coarse: mb.Table) -> None:
    a = mb.bake(teapot, samples="coarse", vertices=(0, 6000), progress=False)
    b = mb.bake(teapot, samples="coarse", vertices=(6000, 12_802), progress=False)
    with pytest.raises(ValueError, match="no shard holds vertices 6000..12802"):
        mb.Table.merge([a])
    with pytest.raises(ValueError, match="overlap"):
        mb.Table.merge([a, b, b])
    with pytest.raises(ValueError, match="different meshes"):
        mb.Table.merge([a, b, mb.bake(corner, samples="coarse", vertices=(0, 5), progress=False)])
    with pytest.raises(ValueError, match="K 8 against 4"):
        mb.Table.merge([a, mb.bake(teapot, samples="coarse", max_bounces=4, vertices=(6000, 12_802), progress=False)])
    with pytest.raises(ValueError, match="is a whole table, not a shard"):
        mb.Table.merge([a, teapot_coarse])
    with pytest.raises(ValueError, match="no shards"):
        mb.Table.merge([])
    with pytest.raises(TypeError, match="takes Tables"):
        mb.Table.merge([a, "b.mbt"])  # type: ignore[list-item]
    with pytest.raises(mb.TableError, match="a shard .* not a whole table"):
        mb.render(teapot, a, size=(8, 8), spp=1)


def test09_progress_is_called_from_the_calling_thread(teapot: mb.Mesh) -> None:
    calls: list[tuple[int, int, int]] = []
    mb.bake(teapot, samples="coarse", progress=lambda d, t: calls.append((d, t, threading.get_ident())))
    assert calls and calls[-1][:2] == (12_802, 12_802)
    assert all(tid == threading.get_ident() for _, _, tid in calls)
    assert [d for d, _, _ in calls] == sorted(d for d, _, _ in calls)


def test10_an_error_in_the_progress_callback_stops_the_bake(teapot: mb.Mesh) -> None:
    def boom(done: int, total: int) -> None:
        raise RuntimeError("stop here")

    start = time.monotonic()
    with pytest.raises(RuntimeError, match="stop here"):
        mb.bake(teapot, progress=boom)  # the paper's 257 samples: seconds if it ran to the end
    assert time.monotonic() - start < 2.0


def test11_ctrl_c_stops_a_long_bake_with_keyboard_interrupt(teapot: mb.Mesh) -> None:
    # A bake of the teapot at 4097 samples per vertex takes many seconds even on a fast machine, so
    # SIGINT after 0.5 s lands inside it however late a loaded machine runs the timer.
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            mb.bake(teapot, samples="latlong:64x64", progress=False)
    finally:
        timer.cancel()
    assert time.monotonic() - start < 3.0, "the bake must stop within moments of Ctrl-C"


def test12_the_gil_is_released_while_baking_and_rendering(teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    # Python code keeps running in another thread while the bake and the render run.
    def count_while(work) -> int:
        done = threading.Event()
        ticks = [0]

        def spin() -> None:
            while not done.is_set():
                ticks[0] += 1

        t = threading.Thread(target=spin)
        t.start()
        work()
        done.set()
        t.join()
        return ticks[0]

    assert count_while(lambda: mb.bake(teapot, samples="coarse", progress=False)) > 10_000
    assert count_while(lambda: mb.render(teapot, teapot_coarse, mode="raytrace", size=(128, 128), spp=4)) > 10_000


def test13_the_progress_bar_draws_only_on_a_terminal() -> None:
    import io

    from mirrorbake._progress import ProgressBar, progress_enabled

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert not progress_enabled(io.StringIO())  # a file or pipe: no bar
    assert progress_enabled(Tty())
    s = Tty()
    bar = ProgressBar("baking teapot", stream=s)
    bar.update(0, 100)
    bar.update(50, 100)
    bar.update(100, 100)
    assert "baking teapot [==============>               ] 50/100" in s.getvalue() and "50/100" in s.getvalue() and "100/100" in s.getvalue()
    bar.close()
    assert s.getvalue().endswith("\r")  # cleared


def test14_direction_masks_follow_the_cli(cli, tmp_path: Path, corner: mb.Mesh) -> None:
    # bake(masks=True) is `bake --masks` byte for byte; the flags preset carries them by default
    out = tmp_path / "m.mbt"
    cli("bake", "corner", "--samples", "coarse", "--masks", "-o", str(out))
    with_masks = mb.bake(corner, samples="coarse", masks=True, progress=False)
    assert with_masks.has_direction_masks and with_masks.to_bytes() == out.read_bytes()
    plain = mb.bake(corner, samples="coarse", progress=False)
    assert not plain.has_direction_masks and len(plain.to_bytes()) < len(with_masks.to_bytes())
    assert mb.bake(corner, preset="flags", samples="coarse", progress=False).has_direction_masks
    assert not mb.bake(corner, preset="flags", samples="coarse", masks=False, progress=False).has_direction_masks
    assert mb.Table.from_bytes(with_masks.to_bytes()).has_direction_masks
    # Hybrid renders the same image from stored masks and from masks computed on the spot
    view = dict(size=(24, 24), spp=1)
    np.testing.assert_array_equal(mb.render(corner, with_masks, mode="hybrid", **view), mb.render(corner, plain, mode="hybrid", **view))
    with pytest.raises(ValueError, match="shard cannot carry direction masks"):
        mb.bake(corner, samples="coarse", masks=True, vertices=(0, 10), progress=False)
