"""The hand-written stubs match the native module (mypy.stubtest), the package and the
examples type-check against them (mypy), and the notebook-style example runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

PY = Path(__file__).resolve().parents[1]


def run(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    # Never from python/: `python -m` would import the source folder instead of the package
    # installed with its native module.
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


def test01_stubtest_finds_the_stubs_exact(tmp_path: Path) -> None:
    pytest.importorskip("mypy")
    out = run("-m", "mypy.stubtest", "mirrorbake._mirrorbake", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr


def test02_the_package_and_examples_type_check(tmp_path: Path) -> None:
    pytest.importorskip("mypy")
    cache = ["--cache-dir", str(tmp_path / "mypy-cache")]
    out = run("-m", "mypy", "--strict", *cache, str(PY / "mirrorbake"), cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    # The examples call into dask, whose API is untyped: strict but for that
    out = run("-m", "mypy", "--strict", "--allow-untyped-calls", "--ignore-missing-imports", *cache, str(PY / "examples"), cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr


def test03_the_notebook_example_runs(tmp_path: Path) -> None:
    env = dict(os.environ, MIRRORBAKE_EXAMPLE_SIZE="64", MIRRORBAKE_EXAMPLE_SPP="1", MPLBACKEND="Agg")
    out = run(str(PY / "examples" / "teapot_notebook.py"), cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr
    assert "table-pixel" in out.stdout and "hybrid" in out.stdout
    if "wrote teapot_modes.png" in out.stdout:
        assert (tmp_path / "teapot_modes.png").stat().st_size > 1000
