"""A bake spread over a Dask cluster: one shard of vertices per task, merged into the table a
single bake gives, byte for byte.

The bake is independent per vertex (each vertex traces its own sample rays against the whole
mesh), so shards need nothing from each other: every task gets the mesh (scattered once to
the workers) and a vertex range, and sends back its shard (a few MB, pickled as its table
file). ``Table.merge`` checks that the shards tile the mesh and come from the same mesh and
options, and joins them.

Run it on this machine (a local cluster of worker processes)::

    python examples/dask_bake.py teapot --workers 2 -o teapot.mbt

or on a real cluster: start a scheduler and workers (``dask scheduler`` on one machine,
``dask worker tcp://SCHEDULER:8786 --nthreads 1`` on each; or dask-jobqueue, dask-kubernetes,
Coiled), install this package on every worker (the same wheel), and point the example at it::

    python examples/dask_bake.py bunny.obj --scheduler tcp://SCHEDULER:8786 -o bunny.mbt

Only the client needs the mesh file: the mesh travels to the workers as arrays. Each worker
bakes with as many threads as it has (``--nthreads``); use more shards than workers
(``--shards``) so fast workers take more of them.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, List, Optional, Sequence, Tuple

import mirrorbake as mb


def shard_ranges(vertex_count: int, shards: int) -> List[Tuple[int, int]]:
    """``shards`` contiguous, non-empty vertex ranges covering 0..vertex_count, sizes within one."""
    shards = max(1, min(shards, vertex_count))
    cuts = [vertex_count * i // shards for i in range(shards + 1)]
    return [(a, b) for a, b in zip(cuts, cuts[1:])]


def bake_shard(mesh: mb.Mesh, first: int, end: int, options: dict[str, Any]) -> mb.Table:
    """One task: the shard of vertices first..end (runs on a worker)."""
    return mb.bake(mesh, vertices=(first, end), progress=False, **options)


def distributed_bake(client: Any, mesh: mb.Mesh, shards: Optional[int] = None, **options: Any) -> mb.Table:
    """Bakes ``mesh`` over the workers of the ``dask.distributed`` ``client``.

    Args:
        client: a connected ``distributed.Client``.
        mesh: the mesh; scattered once to every worker.
        shards: how many vertex ranges (tasks); default: 4 per worker thread.
        **options: passed to ``mirrorbake.bake`` on the workers (``preset``, ``samples``,
            ``max_bounces``, ``threads``, ``encoding``).

    Returns:
        The whole table: the same bytes as ``mirrorbake.bake(mesh, **options)`` in one process.
    """
    if shards is None:
        threads = sum(client.nthreads().values()) or 1
        shards = 4 * threads
    # hash=False: a key of its own, so a bake of the same mesh right after this one cannot race
    # the release of this one's copy on the workers.
    mesh_future = client.scatter(mesh, broadcast=True, hash=False)
    futures = [client.submit(bake_shard, mesh_future, a, b, options, pure=False) for a, b in shard_ranges(mesh.vertex_count, shards)]
    return mb.Table.merge(client.gather(futures))


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mesh", help="mesh file or built-in name (teapot, sphere, mirrors, corner)")
    p.add_argument("-o", "--output", required=True, help="the merged table file")
    p.add_argument("--scheduler", help="a running scheduler's address (tcp://HOST:8786); default: start a local cluster")
    p.add_argument("--workers", type=int, default=2, help="local cluster: worker processes (default 2)")
    p.add_argument("--threads-per-worker", type=int, default=1, help="local cluster: threads per worker (default 1)")
    p.add_argument("--shards", type=int, help="vertex ranges, one task each (default: 4 per worker thread)")
    p.add_argument("--preset", default="compact", help="as mirrorbake bake --preset (default compact)")
    p.add_argument("--samples", default="paper", help="as mirrorbake bake --samples (default paper)")
    p.add_argument("-K", "--max-bounces", type=int, default=8)
    args = p.parse_args(argv)

    from distributed import Client, LocalCluster

    mesh = mb.load_mesh(args.mesh)
    if args.scheduler:
        client = Client(args.scheduler)
        threads = None  # each worker's bake uses all its cores
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=args.threads_per_worker, processes=True)
        client = Client(cluster)
        threads = args.threads_per_worker  # one bake per worker thread, each with that many threads
    with client:
        workers = len(client.nthreads())
        address = client.scheduler.address if client.scheduler else args.scheduler
        start = time.perf_counter()
        table = distributed_bake(client, mesh, shards=args.shards, preset=args.preset, samples=args.samples, max_bounces=args.max_bounces, threads=threads)
        secs = time.perf_counter() - start
    table.save(args.output)
    print(f"baked {mesh.name} ({mesh.vertex_count} vertices) on {workers} workers ({address}) in {secs:.2f} s -> {args.output} ({table.nbytes} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
