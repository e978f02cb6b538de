#!/usr/bin/env bash
# Seeds fuzz/corpus/<target>/ for every target (docs/hostile-input.md, "Fuzzing"): files the
# writers produce (tables in every encoding and both versions, exported GLBs, EXR and PNG
# renders), small hand-made PLY/STL/OBJ/glTF/HDR files, the start of ../shared/assets' meshes
# where that folder exists, and the regression files in fuzz/regressions/<target>/.
# Usage: bash fuzz/seed.sh [path/to/mirrorbake]   (default: target/debug/mirrorbake, built if missing)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/debug/mirrorbake}
[ -x "$bin" ] || cargo build -q -p mirrorbake-cli
c=fuzz/corpus
for t in mesh_obj mesh_ply mesh_stl mesh_gltf baked_glb baked_glb_crc table table_crc env_image scene_file bake_render; do mkdir -p "$c/$t"; done

# Writer outputs
for enc in paper compact flags sparse+oct16+zstd sparse+latlong16+raw+full dense+oct16+zstd+full; do
  "$bin" bake corner --samples coarse -K 3 --encoding "$enc" -o "$c/table/corner-${enc//+/_}.mbt" >/dev/null
done
"$bin" bake sphere --samples coarse -o "$c/table/sphere-compact.mbt" >/dev/null
"$bin" export corner --samples coarse -K 3 -o "$c/baked_glb/corner.glb" >/dev/null
"$bin" export corner --samples coarse -K 3 --preset flags -o "$c/baked_glb/corner-flags.glb" >/dev/null
cp "$c/baked_glb/corner.glb" "$c/mesh_gltf/corner-export.glb"
"$bin" render corner --mode envmap --size 16x8 -o "$c/env_image/render.exr" 2>/dev/null
"$bin" render corner --mode envmap --size 16x8 -o "$c/env_image/render.png" 2>/dev/null
# The checksum-aware targets start from the same valid files (they reseal what they mutate)
cp "$c"/table/*.mbt "$c/table_crc/"
cp "$c"/baked_glb/*.glb "$c/baked_glb_crc/"
# Version-1 tables: the reader's other path (the writer emits v1 when the header says so; the
# test suite's table_format tests pin that layout; a dense v2 table with its version and
# encoding words rewritten is a valid v1 file only after the checksum is redone, so leave
# v1 seeds to the regression files).

# Small hand-made meshes
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 1 0 0\nf 1//1 2//2 3//3\nf 1 3 4\nf 1 2 4 3\no second\nv 2 2 2\nv 3 2 2\nv 2 3 2\nf -3 -2 -1\n' > "$c/mesh_obj/small.obj"
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n1 1 0 0 0 1\n3 0 1 2\n4 0 1 3 2\n' > "$c/mesh_ply/ascii.ply"
python3 - "$c" <<'PY'
import struct, sys, json, base64
c = sys.argv[1]
hdr = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n"
open(f"{c}/mesh_ply/binary_le.ply", "wb").write(hdr + struct.pack("<9f", 0,0,0, 1,0,0, 0,1,0) + bytes([3]) + struct.pack("<3I", 0,1,2))
hdr_be = hdr.replace(b"binary_little_endian", b"binary_big_endian").replace(b"uint", b"int")
open(f"{c}/mesh_ply/binary_be.ply", "wb").write(hdr_be + struct.pack(">9f", 0,0,0, 1,0,0, 0,1,0) + bytes([3]) + struct.pack(">3i", 0,1,2))
tri = lambda n, a, b, d: struct.pack("<12f", *n, *a, *b, *d) + b"\0\0"
open(f"{c}/mesh_stl/binary.stl", "wb").write(b"\0"*80 + struct.pack("<I", 2) + tri((0,0,1),(0,0,0),(1,0,0),(0,1,0)) + tri((0,0,-1),(0,0,0),(0,1,0),(1,0,0)))
open(f"{c}/mesh_stl/ascii.stl", "w").write("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n")
pos = struct.pack("<9f", 0,0,0, 1,0,0, 0,1,0); idx = struct.pack("<3H", 0,1,2) + b"\0\0"
buf = pos + idx
doc = {"asset":{"version":"2.0"},"buffers":[{"byteLength":len(buf),"uri":"data:application/octet-stream;base64,"+base64.b64encode(buf).decode()}],
 "bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],
 "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],
 "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}
open(f"{c}/mesh_gltf/triangle.gltf", "w").write(json.dumps(doc))
# A 16 x 8 Radiance HDR, flat (uncompressed) RGBE
open(f"{c}/env_image/flat.hdr", "wb").write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 8 +X 16\n" + bytes([128, 64, 32, 129]) * 128)
PY
# Scene files: JSON and TOML with every field, the scenes.json camera object, and the entries
# of ../shared/reference/*scenes.json where that folder exists
printf '{"mesh": "corner", "env": "studio", "table": "corner.mbt", "mode": "table-pixel", "origin": [5.0, 4.0, 6.0], "target": [1.0, 1.0, 1.0],\n "up": [0.0, 1.0, 0.0], "fov": 40.0, "width": 40, "height": 30, "spp": 2, "max_bounces": 8, "exposure": 0.5, "env_rotate": 30.0}\n' > "$c/scene_file/flat.json"
printf '{"name": "corner_k8", "mesh": "corner", "camera": {"origin": [5, 4, 6], "target": [1, 1, 1], "up": [0, 1, 0], "vfov": 40},\n "max_reflections": 8, "width": 40, "height": 30, "spp": 2, "image": "a.exr", "mask": "m.exr", "preview": "p.png"}\n' > "$c/scene_file/camera.json"
printf 'mesh = "teapot"\nenv = "city"\nmode = "hybrid"\norigin = [2.6, 1.6, 4.2]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov = 35\nwidth = 64\nheight = 32\nspp = 1\nmax_bounces = 3\nexposure = -1.5\nenv_rotate = 90\n' > "$c/scene_file/flat.toml"
printf 'mesh = "sphere"\nmax_reflections = 2\n\n[camera]\norigin = [0, 0, 4]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov = 30.5\n' > "$c/scene_file/camera.toml"
if [ -d ../shared/reference ]; then
  python3 - "$c" ../shared/reference/*scenes.json <<'PY'
import json, sys
c = sys.argv[1]
for path in sys.argv[2:]:
    for i, entry in enumerate(json.load(open(path)).get("scenes", [])):
        open(f"{c}/scene_file/shared-{path.split('/')[-1][:-5]}-{i}.json", "w").write(json.dumps(entry))
PY
fi
# The start of the shared meshes (whole files make each run slow)
if [ -d ../shared/assets/mesh ]; then
  head -c 16384 ../shared/assets/mesh/bunny.obj | sed '$d' > "$c/mesh_obj/bunny-head.obj"
fi
# Regression files
if [ -d fuzz/regressions ]; then
  for d in fuzz/regressions/*/; do t=$(basename "$d"); mkdir -p "$c/$t"; cp "$d"* "$c/$t/" 2>/dev/null || true; done
fi
for t in "$c"/*; do echo "$(basename "$t"): $(ls "$t" | wc -l) seeds"; done
