"""Shared fixtures: the `mirrorbake` command line (for the byte-for-byte comparisons with the
CLI), built-in meshes, and a table baked once per session."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Callable, List

import pytest

import mirrorbake as mb

REPO = Path(__file__).resolve().parents[2]


def _find_cli() -> Path | None:
    """$MIRRORBAKE_CLI, else the workspace's target/{release,debug}/mirrorbake, else PATH."""
    env = os.environ.get("MIRRORBAKE_CLI")
    if env:
        return Path(env)
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "mirrorbake"
        if p.exists():
            return p
    found = shutil.which("mirrorbake")
    return Path(found) if found else None


@pytest.fixture(scope="session")
def cli() -> Callable[..., subprocess.CompletedProcess]:
    """Runs the `mirrorbake` binary; the tests comparing with the CLI skip without one (and fail
    under CI=true, where scripts/test.sh builds it first)."""
    path = _find_cli()
    if path is None or not path.exists():
        msg = f"no mirrorbake binary (set MIRRORBAKE_CLI or run `cargo build -p mirrorbake-cli`; looked in {REPO / 'target'})"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)

    def run(*args: str, check: bool = True, cwd: Path | None = None) -> subprocess.CompletedProcess:
        out = subprocess.run([str(path), *args], capture_output=True, text=True, cwd=cwd)
        if check and out.returncode != 0:
            raise AssertionError(f"mirrorbake {' '.join(args)} exited {out.returncode}:\n{out.stderr}")
        return out

    return run


@pytest.fixture(scope="session")
def teapot() -> mb.Mesh:
    return mb.load_mesh("teapot")


@pytest.fixture(scope="session")
def corner() -> mb.Mesh:
    return mb.load_mesh("corner")


@pytest.fixture(scope="session")
def teapot_coarse(teapot: mb.Mesh) -> mb.Table:
    """The teapot baked with the coarse layout (65 samples): self-reflection at the spout,
    handle and lid in about a second."""
    return mb.bake(teapot, samples="coarse", progress=False)


def view_args(size: str = "64x48", spp: int = 2) -> List[str]:
    """The CLI's view flags matching `VIEW` below."""
    return ["--origin", "2.6,1.6,4.2", "--target", "0,0.3,0", "--fov", "35", "--size", size, "--spp", str(spp)]


VIEW = dict(camera=mb.Camera((2.6, 1.6, 4.2), (0.0, 0.3, 0.0), fov=35.0), size=(64, 48), spp=2)
