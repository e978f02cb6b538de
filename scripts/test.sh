#!/usr/bin/env bash
# The project's one test command (README "Test"): every suite, Rust, then JavaScript, then Python.
# Each suite prints its runner's own summary; the script fails if any suite fails.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== Rust: cargo test --workspace"
cargo test --workspace

echo "== JavaScript: web/ (node --test; the browser tests drive Debian's chromium)"
cargo build -p mirrorbake-cli
( cd web && npm test )

echo "== Python: python/ (the package built and installed into .venv-py by pip + maturin, one release build; pytest)"
# The tests compare with the CLI built above (target/debug/mirrorbake), byte for byte.
if [ ! -x .venv-py/bin/python ]; then "${PYTHON:-python3}" -m venv .venv-py; fi
.venv-py/bin/python -m pip install -q --upgrade pip
.venv-py/bin/python -m pip install -q "./python[test]"
MIRRORBAKE_CLI="$PWD/target/debug/mirrorbake" .venv-py/bin/pytest -q python/tests
