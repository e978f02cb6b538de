"""Type stubs of the native module (python/src/*.rs), written by hand and checked against it by
``python -m mypy.stubtest mirrorbake._mirrorbake`` in the tests."""

import os
from typing import Any, Callable, Iterable, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Vec3 = Union[Sequence[float], npt.NDArray[np.floating[Any]]]
_Image = Union[npt.ArrayLike, _Path]

__all__ = [
    "BUILTIN_ENVS",
    "BUILTIN_MESHES",
    "Camera",
    "EnvMap",
    "MODES",
    "Mesh",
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

__version__: str
BUILTIN_MESHES: list[str]
BUILTIN_ENVS: list[str]
MODES: list[str]

class TableError(ValueError):
    """A file that is not a valid mirrorbake table, or a shard where a whole table is needed."""

@final
class Mesh:
    """A triangle mesh: positions, one unit normal per vertex, triangles (+Y up, used as given)."""

    def __new__(
        cls,
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        normals: Optional[npt.ArrayLike] = None,
        name: str = "array",
    ) -> "Mesh": ...
    @classmethod
    def from_trimesh(cls, mesh: Any, name: Optional[str] = None) -> "Mesh": ...
    @property
    def vertices(self) -> npt.NDArray[np.float32]: ...
    @property
    def normals(self) -> npt.NDArray[np.float32]: ...
    @property
    def faces(self) -> npt.NDArray[np.uint32]: ...
    @property
    def vertex_count(self) -> int: ...
    @property
    def triangle_count(self) -> int: ...
    @property
    def degenerate_dropped(self) -> int: ...
    @property
    def name(self) -> str: ...
    @property
    def fingerprint(self) -> int: ...
    @property
    def bounds(self) -> Tuple[list[float], list[float]]: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]: ...

@final
class Table:
    """A baked self-reflection table, or a shard of one (a range of the mesh's vertices)."""

    @staticmethod
    def load(path: _Path) -> "Table": ...
    @staticmethod
    def from_bytes(data: bytes, name: str = "bytes") -> "Table": ...
    @staticmethod
    def merge(shards: Iterable["Table"]) -> "Table": ...
    def save(self, path: _Path) -> None: ...
    def to_bytes(self) -> bytes: ...
    @property
    def k(self) -> npt.NDArray[np.uint8]: ...
    @property
    def exit(self) -> npt.NDArray[np.uint16]: ...
    def exit_directions(self) -> npt.NDArray[np.float32]: ...
    @property
    def nbytes(self) -> int: ...
    @property
    def report(self) -> Optional[dict[str, Any]]: ...
    def k_histogram(self) -> list[int]: ...
    @property
    def vertices(self) -> range: ...
    @property
    def is_shard(self) -> bool: ...
    @property
    def mesh_vertex_count(self) -> int: ...
    @property
    def mesh_fingerprint(self) -> int: ...
    @property
    def sample_count(self) -> int: ...
    @property
    def samples(self) -> str: ...
    @property
    def max_bounces(self) -> int: ...
    @property
    def encoding(self) -> str: ...
    @property
    def is_flag_only(self) -> bool: ...
    @property
    def has_direction_masks(self) -> bool: ...
    @property
    def rays_traced(self) -> int: ...
    @property
    def source(self) -> str: ...
    def __eq__(self, other: object, /) -> bool: ...
    __hash__: None  # type: ignore[assignment]
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]: ...

@final
class Camera:
    """A pinhole camera; ``fov`` is the vertical field of view in degrees."""

    def __new__(
        cls,
        origin: _Vec3,
        target: _Vec3 = (0.0, 0.0, 0.0),
        up: _Vec3 = (0.0, 1.0, 0.0),
        fov: float = 35.0,
    ) -> "Camera": ...
    @classmethod
    def auto(cls, mesh: Mesh, fov: float = 35.0) -> "Camera": ...
    @property
    def origin(self) -> Tuple[float, float, float]: ...
    @property
    def target(self) -> Tuple[float, float, float]: ...
    @property
    def up(self) -> Tuple[float, float, float]: ...
    @property
    def fov(self) -> float: ...
    def __eq__(self, other: object, /) -> bool: ...
    __hash__: None  # type: ignore[assignment]
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]: ...

@final
class EnvMap:
    """An equirectangular (W = 2H) linear-RGB environment map."""

    def __new__(cls, pixels: npt.ArrayLike, name: str = "array") -> "EnvMap": ...
    @property
    def pixels(self) -> npt.NDArray[np.float32]: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def name(self) -> str: ...
    def radiance(self, directions: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]: ...

@final
class Scene:
    """A mesh, its BVH, table and environment, set up once to render many views."""

    def __new__(
        cls,
        mesh: Mesh,
        table: Optional[Table] = None,
        env: Union[str, "os.PathLike[str]", EnvMap, npt.ArrayLike, None] = None,
        threads: Optional[int] = None,
    ) -> "Scene": ...
    def render(
        self,
        mode: str = "table-pixel",
        camera: Optional[Camera] = None,
        size: Tuple[int, int] = (512, 512),
        spp: int = 4,
        max_bounces: Optional[int] = None,
        exposure: float = 0.0,
        env_rotate: float = 0.0,
        metal: Union[str, Tuple[Sequence[float], Sequence[float]], None] = None,
    ) -> npt.NDArray[np.float32]: ...

def load_mesh(path: _Path) -> Mesh: ...
def load_env(path: _Path) -> EnvMap: ...
def bake(
    mesh: Mesh,
    preset: str = "compact",
    samples: str = "paper",
    max_bounces: int = 8,
    threads: Optional[int] = None,
    vertices: Optional[Tuple[int, int]] = None,
    encoding: Optional[str] = None,
    progress: Optional[Callable[[int, int], object]] = None,
    masks: Optional[bool] = None,
) -> Table: ...
def render(
    mesh: Mesh,
    table: Optional[Table] = None,
    env: Union[str, "os.PathLike[str]", EnvMap, npt.ArrayLike, None] = None,
    mode: str = "table-pixel",
    camera: Optional[Camera] = None,
    size: Tuple[int, int] = (512, 512),
    spp: int = 4,
    max_bounces: Optional[int] = None,
    exposure: float = 0.0,
    env_rotate: float = 0.0,
    threads: Optional[int] = None,
    metal: Union[str, Tuple[Sequence[float], Sequence[float]], None] = None,
) -> npt.NDArray[np.float32]: ...
def compare(
    a: _Image,
    b: _Image,
    mask: Union[npt.ArrayLike, _Path, None] = None,
    exposure: float = 0.0,
) -> dict[str, Any]: ...
def read_image(path: _Path) -> npt.NDArray[np.float32]: ...
def write_image(path: _Path, image: _Image, exposure: float = 0.0) -> None: ...
def _table_from_pickle(data: bytes, source: str, report: Optional[str]) -> Table: ...
