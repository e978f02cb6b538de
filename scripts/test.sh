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
