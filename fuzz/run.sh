#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each, one process at a time (libFuzzer's default, no -jobs), and prints one line per target:
# executions, wall time, crashes (docs/hostile-input.md, "Fuzzing"). Fails if any target
# crashes; the crashing input is in fuzz/artifacts/<target>/.
# Usage: bash fuzz/run.sh SECONDS [TARGET...]   (seed first: bash fuzz/seed.sh)
set -uo pipefail
cd "$(dirname "$0")/.."
secs=${1:?seconds per target}
shift
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(mesh_obj mesh_ply mesh_stl mesh_gltf baked_glb baked_glb_crc table table_crc env_image scene_file bake_render)
cargo +nightly fuzz build -s none >/dev/null 2>&1 || { cargo +nightly fuzz build -s none; exit 1; }
failed=0
mkdir -p fuzz/logs
for t in "${targets[@]}"; do
  mkdir -p "fuzz/corpus/$t"
  log="fuzz/logs/$t.log"
  start=$(date +%s%N)
  # -malloc_limit_mb: an allocation past 64 MiB from an input of at most 64 KiB is a bug (the
  # targets run under small limits, fuzz_targets/common.rs); -rss_limit_mb likewise.
  cargo +nightly fuzz run -s none "$t" "fuzz/corpus/$t" -- \
    -max_total_time="$secs" -max_len=65536 -malloc_limit_mb=64 -rss_limit_mb=512 -timeout=10 -print_final_stats=1 >"$log" 2>&1
  rc=$?
  wall_ms=$(( ($(date +%s%N) - start) / 1000000 ))
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  crashes=$(ls "fuzz/artifacts/$t" 2>/dev/null | grep -c -E '^(crash|oom|leak|timeout|slow-unit)-' || true)
  printf '%-12s executions %10s  wall %4d.%01d s  exit %d  artifacts %s\n' "$t" "${execs:-?}" $((wall_ms / 1000)) $((wall_ms % 1000 / 100)) "$rc" "$crashes"
  if [ $rc -ne 0 ]; then failed=1; grep -E -A3 'panicked at|ERROR: libFuzzer|out-of-memory|malloc\(' "$log" | head -20; grep -E -A1 '^Reproduce with' "$log"; fi
done
exit $failed
