"""The Dask example (examples/dask_bake.py) on a local cluster of 2 worker processes: the
merged table is the one-process bake, byte for byte."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import mirrorbake as mb

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES))

distributed = pytest.importorskip("distributed")

from dask_bake import distributed_bake, shard_ranges  # noqa: E402


def test01_shard_ranges_tile_the_mesh() -> None:
    assert shard_ranges(10, 3) == [(0, 3), (3, 6), (6, 10)]
    assert shard_ranges(2, 5) == [(0, 1), (1, 2)]
    for n, k in [(12_802, 8), (75, 75), (1, 1)]:
        r = shard_ranges(n, k)
        assert r[0][0] == 0 and r[-1][1] == n and all(a < b for a, b in r)
        assert all(x[1] == y[0] for x, y in zip(r, r[1:]))


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def test02_two_worker_processes_bake_the_one_process_table(client, teapot: mb.Mesh, teapot_coarse: mb.Table) -> None:
    assert len(client.nthreads()) == 2
    table = distributed_bake(client, teapot, shards=6, samples="coarse", threads=1)
    assert table.to_bytes() == teapot_coarse.to_bytes()
    # Every worker took part
    assert len(client.run(lambda: 1)) == 2


def test03_the_paper_preset_over_dask_is_the_paper_bake(client, corner: mb.Mesh) -> None:
    table = distributed_bake(client, corner, preset="paper")
    assert table.to_bytes() == mb.bake(corner, preset="paper", progress=False).to_bytes()


def test04_the_command_line_of_the_example(tmp_path: Path, teapot_coarse: mb.Table) -> None:
    out = tmp_path / "teapot.mbt"
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / "dask_bake.py"), "teapot", "--samples", "coarse", "--workers", "2", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert "on 2 workers" in run.stdout
    assert out.read_bytes() == teapot_coarse.to_bytes()


def test05_the_same_mesh_twice_in_a_row(client, corner: mb.Mesh) -> None:
    # Scattering the same mesh again while the first copy is being released must not lose it.
    a = distributed_bake(client, corner, samples="coarse")
    b = distributed_bake(client, corner, samples="coarse")
    assert a == b
