"""mirrorbake: mirror objects with their reflections of themselves, from numpy.

Bake, once per mesh, where each vertex's mirror rays finally leave the object (Nakatani et al.,
"Fast Rendering of Specular Objects Taking into Account Self-Reflection", 2006), then render
the self-reflections at close to the price of environment mapping::

    import mirrorbake as mb
    mesh = mb.load_mesh("teapot")            # or mb.Mesh(vertices, faces), mb.Mesh.from_trimesh(m)
    table = mb.bake(mesh)                    # the paper's 257 samples per vertex, K = 8
    image = mb.render(mesh, table, env="city", camera=mb.Camera((2.6, 1.6, 4.2)))
    mb.write_image("teapot.png", image)      # image: (512, 512, 3) float32, linear

Conventions (the project's SPEC):

- World: right-handed, +Y up, any unit of length; meshes are used as given. Arrays are rows
  per element, as in trimesh: ``vertices`` (N, 3) float, ``faces`` (M, 3) int, ``normals``
  (N, 3) float (unit; the file's, else smooth area-weighted).
- Camera: pinhole, vertical field of view in degrees; looking from +Z at the origin with up
  +Y, world +X is on the right of the image. Images are (H, W, 3) float32 linear RGB, row 0
  at the top.
- Environment maps: equirectangular (W = 2H), linear RGB; a direction d = (x, y, z) toward
  the environment reads u = fract(atan2(x, -z) / 2 pi), v = acos(y) / pi: the top row is +Y,
  the centre +Z, u = 0.25 is +X.
- Material: a two-sided perfect mirror. K (``max_bounces``) counts reflections on the
  object; a path still on it after K reflections is black.

Errors are Python exceptions carrying the Rust message, which names the file or the element
at fault: ``ValueError`` for bad arrays and values (wrong shape, NaN, an index out of range,
no triangles), ``TypeError`` for arrays of the wrong kind (float16, integer vertices, float
faces), ``FileNotFoundError`` / ``OSError`` for files, ``TableError`` (a ``ValueError``) for a
file that is not a valid table, ``KeyboardInterrupt`` when Ctrl-C stops a bake. The GIL is
released while baking and rendering.

A bake is independent per vertex: ``bake(mesh, vertices=range(a, b))`` bakes a shard and
``Table.merge(shards)`` joins shards into the table one bake gives, byte for byte; see
``examples/dask_bake.py`` for a bake spread over a Dask cluster.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Callable, Optional, Sequence, Tuple, Union

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

from . import _mirrorbake
from ._mirrorbake import (
    BUILTIN_ENVS,
    BUILTIN_MESHES,
    MODES,
    Camera,
    EnvMap,
    Mesh,
    Scene,
    Table,
    TableError,
    __version__,
    compare,
    load_env,
    load_mesh,
    read_image,
    write_image,
)
from ._progress import ProgressBar, progress_enabled

__all__ = [
    "BUILTIN_ENVS",
    "BUILTIN_MESHES",
    "MODES",
    "Camera",
    "EnvMap",
    "Mesh",
    "ProgressBar",
    "Scene",
    "Table",
    "TableError",
    "__version__",
    "bake",
    "compare",
    "load_env",
    "load_mesh",
    "read_image",
    "render",
    "write_image",
]

Progress = Union[bool, Callable[[int, int], object]]


def bake(
    mesh: Mesh,
    preset: str = "compact",
    samples: str = "paper",
    max_bounces: int = 8,
    threads: Optional[int] = None,
    progress: Progress = True,
    vertices: Union[range, Tuple[int, int], None] = None,
    encoding: Optional[str] = None,
    masks: Optional[bool] = None,
) -> Table:
    """Bakes the self-reflection table of ``mesh`` (the paper's precomputation).

    For every vertex and each of its sample rays (in the vertex's tangent frame), the view ray
    is reflected about the vertex normal and followed on the object: the table stores how many
    reflections k it makes there and, for k >= 2, where it leaves. The same bytes as
    ``mirrorbake bake MESH --preset PRESET`` at any thread count.

    Args:
        mesh: the mesh to bake.
        preset: how the table is stored: ``"compact"`` (sparse + zstd, 0.86 MB for the teapot),
            ``"paper"`` (dense, 9.9 MB, the paper's table exactly) or ``"flags"`` (1 bit per
            sample, for mode ``"hybrid"`` only). All bake the same samples.
        samples: sample rays per vertex: ``"paper"`` (16 x 16 + 1 = 257), ``"coarse"`` (65),
            ``"fine"`` (1025) or ``"latlong:AxR"``.
        max_bounces: K, reflections counted on the object, 1..255.
        threads: worker threads; None uses all cores.
        progress: True draws a progress bar on stderr when it is a terminal (not in a
            notebook); False draws none; a callable is called as ``progress(done, total)``
            (vertices) from the calling thread about every 50 ms, e.g. a tqdm's update.
        vertices: bake only these vertices (``range(a, b)`` or ``(a, b)``, step 1): a shard,
            for ``Table.merge``.
        encoding: storage overriding the preset's, as ``mirrorbake bake --encoding``
            (e.g. ``"sparse+oct16+zstd"``).
        masks: also compute hybrid's direction masks (its conservative flag, docs/hybrid.md)
            into the table, as ``mirrorbake bake --masks``; None: only for the ``"flags"``
            preset of a whole bake. Seconds on a 25 k-triangle mesh; without them a hybrid
            render computes them when it starts.

    Returns:
        The table (a shard when ``vertices`` is given), with its ``report``.

    Raises:
        ValueError: an unknown preset, sample layout or encoding, K outside 1..255, an empty
            vertex range or one past the mesh, masks=True with vertices.
        KeyboardInterrupt: Ctrl-C during the bake (it stops within a few milliseconds).
    """
    span = _vertex_span(vertices)
    callback: Optional[Callable[[int, int], object]]
    bar: Optional[ProgressBar] = None
    if callable(progress):
        callback = progress
    elif progress and progress_enabled():
        bar = ProgressBar(f"baking {mesh.name}")
        callback = bar.update
    else:
        callback = None
    try:
        return _mirrorbake.bake(
            mesh,
            preset=preset,
            samples=samples,
            max_bounces=max_bounces,
            threads=threads,
            vertices=span,
            encoding=encoding,
            progress=callback,
            masks=masks,
        )
    finally:
        if bar is not None:
            bar.close()


def render(
    mesh: Mesh,
    table: Optional[Table] = None,
    env: Union[str, "os.PathLike[str]", EnvMap, "npt.ArrayLike"] = "city",
    mode: str = "table-pixel",
    camera: Optional[Camera] = None,
    size: Tuple[int, int] = (512, 512),
    spp: int = 4,
    max_bounces: Optional[int] = None,
    exposure: float = 0.0,
    env_rotate: float = 0.0,
    threads: Optional[int] = None,
    metal: Union[str, Tuple[Sequence[float], Sequence[float]], None] = None,
) -> "npt.NDArray[np.float32]":
    """Renders ``mesh`` in ``mode``: the image ``mirrorbake render ... -o out.exr`` writes.

    Args:
        mesh: the mesh.
        table: its table (``bake``, ``Table.load``), for the modes that read one:
            ``table-vertex``, ``table-pixel``, ``hybrid`` (a flags table: ``hybrid`` only).
        env: the environment: a built-in name (``"city"``, ``"studio"``), an image file, an
            ``EnvMap`` or an (H, 2H, 3) linear float array.
        mode: ``envmap``, ``table-vertex`` (the paper), ``table-pixel`` (per pixel),
            ``raytrace`` (the truth) or ``hybrid`` (traced where the table flags).
        camera: the view; None frames the mesh as the CLI does (``Camera.auto``).
        size: (width, height) in pixels.
        spp: samples per pixel, stratified, box filter.
        max_bounces: K; None: the table's K, else 8.
        exposure: the result is linear radiance x 2^exposure (0: as the CLI's EXR).
        env_rotate: rotates the environment about +Y, degrees.
        threads: worker threads; None uses all cores.
        metal: the object's material: None (the perfect mirror), a preset (``"gold"``,
            ``"copper"``, ``"silver"``, ``"aluminium"``, ``"chrome"``, ``"mirror"``) or
            ``(eta, k)``, each three floats R, G, B: a conductor whose Fresnel term multiplies
            every reflection (docs/metals.md), as ``mirrorbake render --metal``.

    Returns:
        (height, width, 3) float32 linear RGB, row 0 at the top.

    Raises:
        ValueError: an unknown mode, a table mode without a table, a table baked with
            another K, a bad camera or size, an unknown metal or a bad eta / k. TableError: a table of another mesh, or a shard.
    """
    return _mirrorbake.render(
        mesh,
        table,
        env=env,
        mode=mode,
        camera=camera,
        size=size,
        spp=spp,
        max_bounces=max_bounces,
        exposure=exposure,
        env_rotate=env_rotate,
        threads=threads,
        metal=metal,
    )


def _vertex_span(vertices: Union[range, Tuple[int, int], None]) -> Optional[Tuple[int, int]]:
    """``range(a, b)`` or ``(a, b)`` as ``(a, b)``; a step other than 1 is refused."""
    if vertices is None:
        return None
    if isinstance(vertices, range):
        if vertices.step != 1:
            raise ValueError(f"vertices={vertices!r}: a shard is a contiguous range (step 1)")
        a, b = vertices.start, vertices.stop
    else:
        try:
            a, b = vertices
        except (TypeError, ValueError):
            raise TypeError(f"vertices must be a range or a pair (first, end), got {vertices!r}") from None
    if not (isinstance(a, int) and isinstance(b, int)) or a < 0 or b < 0:
        raise ValueError(f"vertices={vertices!r}: expected two vertex indices >= 0")
    return (a, b)
