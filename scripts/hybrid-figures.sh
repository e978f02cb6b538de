#!/usr/bin/env bash
# The figures of docs/hybrid.md: hybrid with each flag on the study's three scenes, 256², 4 spp,
# audited for misses, and compared with raytrace on the same pixel samples.
# Usage: bash scripts/hybrid-figures.sh [OUT_DIR]   (needs target/debug/mirrorbake, or MIRRORBAKE=path, and ../shared)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
B=${MIRRORBAKE:-$root/target/debug/mirrorbake}
out=${1:-$root/out/hybrid-figures}
mkdir -p "$out" && cd "$out"
bunny=$root/../shared/assets/mesh/bunny.obj
for sc in "teapot_studio teapot studio 2.6,1.6,4.2 0,0,0 35" "teapot_spout_city teapot city 2.2,0.5,1.2 0.9,0.1,0 30" "bunny_city $bunny city 0,0.6,4.5 0,0,0 35"; do
  set -- $sc
  common=(--env "$3" --origin="$4" --target="$5" --fov "$6" --size 256x256 --spp 4)
  $B render "$2" "${common[@]}" --mode raytrace -o "$1_raytrace.exr" 2>/dev/null
  for flag in table conservative; do
    start=$(date +%s.%N)
    $B render "$2" "${common[@]}" --mode hybrid --hybrid-flag $flag --audit-misses --json -o "$1_$flag.exr" > "$1_$flag.json" 2>/dev/null
    secs=$(echo "$(date +%s.%N) - $start" | bc)
    echo "$1 $flag: $(cat "$1_$flag.json") wall ${secs}s"
    echo "  vs raytrace: $($B compare "$1_$flag.exr" "$1_raytrace.exr" 2>&1 | tr '\n' ' ')"
  done
done
