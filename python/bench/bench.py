"""Figures for the Python package (a benchmark, not a test): bake and render throughput from
Python against the `mirrorbake` command in the same run, the Dask bake on a local cluster of
2 worker processes against one process, and the wheel's size.

    cargo build --release -p mirrorbake-cli
    maturin build --release -m python/Cargo.toml      # the wheel whose size is reported
    python python/bench/bench.py [--cli target/release/mirrorbake] [--repeats 5]

Bake: the teapot at the paper's settings (12,802 vertices x 257 samples, K = 8, compact), the
trace throughput each bake reports (rays/s, the same counter in both) and the wall time
(Python: `bake()` + `save()`; CLI: the whole process, mesh built in). Render: table-pixel and
raytrace at 512 x 512, 4 spp, the CLI's own render time (`--json` render_ms: the film only)
and its process time, against `render()`'s call (the environment loaded once; the scene's
set-up, BVH and table check, included in every call), and `Scene.render` (set up once: the
film only, like render_ms). Medians and bests
of `--repeats` runs, Python and CLI interleaved.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Dict, List

import mirrorbake as mb

REPO = Path(__file__).resolve().parents[2]
VIEW = ["--origin", "2.6,1.6,4.2", "--target", "0,0.3,0", "--fov", "35", "--size", "512x512", "--spp", "4"]


def median_of(repeats: int, f: Callable[[], float]) -> float:
    return statistics.median(f() for _ in range(repeats))


def stats(xs: List[float]) -> Dict[str, float]:
    """Median and best of repeated runs (the best is the one least disturbed by other load)."""
    return {"median": statistics.median(xs), "best": min(xs)}


def run_cli(cli: Path, *args: str) -> subprocess.CompletedProcess:
    out = subprocess.run([str(cli), *args], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"mirrorbake {' '.join(args)}: {out.stderr}")
    return out


def bench_bake(cli: Path, repeats: int, tmp: Path) -> Dict[str, Any]:
    mesh = mb.load_mesh("teapot")
    py_rays: List[float] = []
    py_wall: List[float] = []
    cli_rays: List[float] = []
    cli_wall: List[float] = []
    for _ in range(repeats):
        start = time.perf_counter()
        t = mb.bake(mesh, progress=False)
        t.save(tmp / "py.mbt")
        py_wall.append(time.perf_counter() - start)
        assert t.report is not None
        py_rays.append(t.report["rays_per_sec"])
        start = time.perf_counter()
        out = run_cli(cli, "bake", "teapot", "--json", "-o", str(tmp / "cli.mbt"))
        cli_wall.append(time.perf_counter() - start)
        cli_rays.append(json.loads(out.stdout)["rays_per_sec"])
    assert (tmp / "py.mbt").read_bytes() == (tmp / "cli.mbt").read_bytes(), "Python and CLI tables differ"
    return {
        "python_Mrays_per_s": {"median": statistics.median(py_rays) / 1e6, "best": max(py_rays) / 1e6},
        "cli_Mrays_per_s": {"median": statistics.median(cli_rays) / 1e6, "best": max(cli_rays) / 1e6},
        "python_wall_s": stats(py_wall),
        "cli_wall_s": stats(cli_wall),
    }


def bench_render(cli: Path, repeats: int, tmp: Path, table_path: Path) -> Dict[str, Any]:
    mesh = mb.load_mesh("teapot")
    table = mb.Table.load(table_path)
    cam = mb.Camera((2.6, 1.6, 4.2), (0.0, 0.3, 0.0), fov=35.0)
    city = mb.load_env("city")  # decoded once, as a Python session would
    out: Dict[str, Any] = {}
    for mode in ["table-pixel", "raytrace"]:
        py_ms: List[float] = []
        scene_ms: List[float] = []
        cli_ms: List[float] = []
        cli_wall: List[float] = []
        scene = mb.Scene(mesh, table, env=city)
        for _ in range(repeats):
            start = time.perf_counter()
            img = mb.render(mesh, table, env=city, mode=mode, camera=cam, size=(512, 512), spp=4)
            py_ms.append(1e3 * (time.perf_counter() - start))
            start = time.perf_counter()
            frame = scene.render(mode, camera=cam, size=(512, 512), spp=4)
            scene_ms.append(1e3 * (time.perf_counter() - start))
            assert (frame == img).all()
            start = time.perf_counter()
            r = run_cli(cli, "render", "teapot", "--mode", mode, "--table", str(table_path), "--env", "city", *VIEW, "--json", "-o", str(tmp / "cli.exr"))
            cli_wall.append(1e3 * (time.perf_counter() - start))
            cli_ms.append(json.loads(r.stdout)["render_ms"])
        mb.write_image(tmp / "py.exr", img)
        assert (tmp / "py.exr").read_bytes() == (tmp / "cli.exr").read_bytes(), f"{mode}: images differ"
        out[mode] = {
            "python_call_ms": stats(py_ms),
            "python_scene_render_ms": stats(scene_ms),
            "cli_render_ms": stats(cli_ms),
            "cli_process_ms": stats(cli_wall),
        }
    return out


def bench_dask(repeats: int) -> Dict[str, Any]:
    sys.path.insert(0, str(REPO / "python" / "examples"))
    from dask_bake import distributed_bake
    from distributed import Client, LocalCluster

    mesh = mb.load_mesh("teapot")
    one = median_of(repeats, lambda: _timed(lambda: mb.bake(mesh, progress=False)))
    start = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    startup = time.perf_counter() - start
    try:
        two = median_of(repeats, lambda: _timed(lambda: distributed_bake(client, mesh, threads=1)))
        same = distributed_bake(client, mesh, threads=1).to_bytes() == mb.bake(mesh, progress=False).to_bytes()
    finally:
        client.close()
        cluster.close()
    return {"one_process_s": one, "dask_2_workers_s": two, "cluster_startup_s": startup, "byte_identical": same}


def _timed(f: Callable[[], Any]) -> float:
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


def wheel_size() -> Dict[str, Any]:
    wheels = sorted((REPO / "target" / "wheels").glob("mirrorbake-*.whl"), key=os.path.getmtime)
    if not wheels:
        return {"wheel": None}
    w = wheels[-1]
    return {"wheel": w.name, "wheel_bytes": w.stat().st_size}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cli", type=Path, default=REPO / "target" / "release" / "mirrorbake")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--skip-dask", action="store_true")
    args = p.parse_args()
    results: Dict[str, Any] = {"cpus": os.cpu_count()}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        results["bake"] = bench_bake(args.cli, args.repeats, tmp)
        results["render"] = bench_render(args.cli, args.repeats, tmp, tmp / "cli.mbt")
    if not args.skip_dask:
        results["dask"] = bench_dask(max(1, args.repeats // 2))
    results.update(wheel_size())
    print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
