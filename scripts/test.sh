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

# Fuzz smoke run (docs/hostile-input.md, "Fuzzing"): every target for a few seconds from its
# seeds and regression files, so a fixed crash that comes back fails the suite. Needs the
# nightly toolchain and cargo-fuzz; skipped with a message where they are missing.
# MIRRORBAKE_FUZZ_SECONDS sets the seconds per target; the default, 0, skips it (building the
# fuzz targets takes ~10 minutes on 2 cores; the crashes found so far replay in the normal suite,
# crates/mirrorbake-assets/tests/fuzz_regressions.rs). MIRRORBAKE_FUZZ_SECONDS=8 runs it.
fuzz_secs=${MIRRORBAKE_FUZZ_SECONDS:-0}
if [ "$fuzz_secs" = 0 ]; then
  echo "== Fuzz: skipped (MIRRORBAKE_FUZZ_SECONDS=0)"
elif cargo +nightly fuzz --version >/dev/null 2>&1; then
  echo "== Fuzz: ${fuzz_secs} s per target (cargo +nightly fuzz)"
  bash fuzz/seed.sh target/debug/mirrorbake >/dev/null
  bash fuzz/run.sh "$fuzz_secs"
else
  echo "== Fuzz: skipped (needs 'rustup toolchain install nightly' and 'cargo install cargo-fuzz')"
fi
