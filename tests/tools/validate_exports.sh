#!/bin/bash
# `mien export … --out FILE.glb` on animations of every kind (each curve, speech, a
# still face, a range), then the Khronos glTF-Validator on each: no errors and no warnings.
#   validate_exports.sh MIEN NODE
set -euo pipefail
mien=$1 node=$2
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cp "$here/../data/gltf/every-kind.json" "$work/every-kind.json"
"$mien" export "$work/every-kind.json" --out "$work/every-kind.glb"
"$mien" export "$work/every-kind.json" --from 7.5 --to 30 --out "$work/range.glb"
cat >"$work/still.json" <<'JSON'
{"format": "mien-animation", "version": 3, "fps": 30, "keyframes": []}
JSON
"$mien" export "$work/still.json" --expression happy --out "$work/still.glb"
"$mien" speak "Hello there, how are you?" --start 3 --out "$work/spoken.json"
"$mien" export "$work/spoken.json" --out "$work/spoken.glb"
"$node" "$here/validate-gltf.mjs" --strict "$work"/*.glb
