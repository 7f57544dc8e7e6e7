#!/usr/bin/env bash
# Writes a seed corpus for fuzz_ply into DIR: small valid files in every encoding, with
# polygons, extra properties and elements, and broken variants (truncated, bad counts).
#   tests/fuzz/make_corpus.sh BUILD_DIR CORPUS_DIR
set -euo pipefail
build=$1
out=$2
mkdir -p "$out"
"$build/gls" synth sheet --vertices 16 --noise 0.1 --out "$out/sheet_ascii.ply" --ascii 2>/dev/null
"$build/gls" synth torus --vertices 12 --noise 0.1 --out "$out/torus_le.ply" 2>/dev/null
cat > "$out/extra_ascii.ply" <<'PLY'
ply
format ascii 1.0
comment extra properties, a quad and an extra element
obj_info scanner test
element vertex 4
property double x
property float y
property float z
property uchar red
property int16 s
property float confidence
element face 2
property list uchar int vertex_indices
property list ushort float texcoord
element material 1
property uint id
end_header
0 0 0 255 -7 0.5
1 0 0 0 300 1.5
1 1 0.25 9 -32768 nan
0 1 -0 1 0 1e-38
3 0 1 2 2 0.5 0.25
4 0 2 3 1 0
7
PLY
# Big-endian copy of the torus header + body, and broken variants.
python3 - "$out" <<'PY'
import struct, sys, os
out = sys.argv[1]
verts = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.5)]
body = b"".join(struct.pack(">fff", *v) for v in verts) + struct.pack(">Biii", 3, 0, 1, 2)
header = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
open(os.path.join(out, "triangle_be.ply"), "wb").write(header + body)
open(os.path.join(out, "truncated_be.ply"), "wb").write(header + body[:-3])
open(os.path.join(out, "count_be.ply"), "wb").write(header.replace(b"vertex 3", b"vertex 300") + body)
open(os.path.join(out, "index_be.ply"), "wb").write(header + body[:-4] + struct.pack(">i", 9))
PY
head -c 200 "$out/torus_le.ply" > "$out/torus_truncated.ply"
sed 's/element vertex 16/element vertex 17/' "$out/sheet_ascii.ply" > "$out/sheet_count.ply"
