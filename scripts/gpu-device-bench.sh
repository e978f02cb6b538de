#!/usr/bin/env bash
# Issue 14's figures on a real GPU, as one short script for the `device` machine (a few minutes):
# frame times of every GPU mode (`bench gpu`, absolute ms; goal < 1 ms per 1080p frame for
# table-pixel and hybrid), the GPU bake against the CPU's at 12.8 k and 100 k vertices, and the
# GPU bake of teapot:200 (1.28 M vertices; goal under a second), its table checked by `info`.
# (`bench gpu --mesh teapot:200` is left out: it bakes the table and the hybrid's direction
# masks for 2.5 M triangles on the CPU first, minutes even on 16 cores.)
# Usage: bash scripts/gpu-device-bench.sh [OUT_DIR]   (builds the release binary if missing; needs ../shared)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-${OUT:-$root/out/gpu-device}}
mkdir -p "$out"
[ -x "$root/target/release/mirrorbake" ] || cargo build --release -p mirrorbake-cli --manifest-path "$root/Cargo.toml"
B=$root/target/release/mirrorbake
{
  echo "== adapter"; nvidia-smi -L 2>/dev/null || true
  echo "== bench gpu (teapot, 60 frames)"; $B bench gpu --frames 60
  echo "== bench scale, CPU and GPU"; $B bench scale --segments 20,56 --gpu
  echo "== bake --gpu teapot:200"; /usr/bin/time -v $B bake teapot:200 --gpu -o "$out/t200.mbt" 2>&1 | grep -E "rays traced|time|table|Maximum resident|Elapsed"
  echo "== info"; $B info "$out/t200.mbt" --mesh teapot:200 | tail -3
} 2>&1 | tee "$out/gpu-device-bench.txt"
rm -f "$out/t200.mbt"
