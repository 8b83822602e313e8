#!/usr/bin/env bash
# The Dockerfile's stages without a Docker engine: docker/build-stage installs into a scratch
# prefix (reusing BUILD_DIR), docker/runtime-stage --check proves apt can install the runtime
# packages, and the installed tree serves the API and the editor on its own.
#   tests/deploy/stages_test.sh BUILD_DIR
set -euo pipefail
# (grep without -q below: -q stops reading at the first match, and curl, cut off, fails the pipe.)
root=$(cd "$(dirname "$0")/../.." && pwd)
build_dir=$(cd "${1:?usage: stages_test.sh BUILD_DIR}" && pwd)
scratch=$(mktemp -d)
server=""
trap '[ -n "$server" ] && kill "$server" 2>/dev/null; rm -rf "$scratch"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$root/docker/build-stage" --build-dir "$build_dir" --prefix "$scratch/opt"
[ -x "$scratch/opt/bin/mien" ] || fail "no bin/mien"
[ -f "$scratch/opt/share/mien/face.gltf" ] || fail "no share/mien/face.gltf"
[ -f "$scratch/opt/share/mien/web/index.html" ] || fail "no share/mien/web/index.html"
[ -f "$scratch/opt/share/mien/web/node_modules/three/build/three.module.js" ] || fail "no three.js"
grep -qx libopenimageio2.4 "$scratch/opt/runtime-packages.txt" || fail "runtime packages lack OpenImageIO"
# (the libraries opened when first used, not linked, too)
for p in libosmesa6 libegl1 libespeak-ng1 libpq5 libsndfile1 libpocketsphinx3 libarchive13; do
  grep -qx "$p" "$scratch/opt/runtime-packages.txt" || fail "runtime packages lack $p"
done
"$root/docker/runtime-stage" "$scratch/opt" --check

# The installed tree on its own, from an unrelated directory, as the image runs it.
cd "$scratch"
env -u MIEN_DATA_DIR -u MIEN_WEB MIEN_HOST=127.0.0.1 MIEN_PORT=0 MIEN_DATA="$scratch/data" \
  "$scratch/opt/bin/mien" serve > "$scratch/log" 2>&1 &
server=$!
for _ in $(seq 100); do grep -q "listening on" "$scratch/log" && break; sleep 0.1; done
port=$(sed -n 's/.*listening on http:\/\/127.0.0.1:\([0-9]*\).*/\1/p' "$scratch/log" | head -1)
[ -n "$port" ] || { cat "$scratch/log"; fail "the installed server did not start"; }
base=http://127.0.0.1:$port
curl -fsS "$base/api/v1/health" | grep '"status"' >/dev/null || fail "no health"
curl -fsS "$base/" | grep '<title>Mien' >/dev/null || fail "the editor is not served at /"
curl -fsS -o /dev/null "$base/node_modules/three/build/three.module.js" || fail "three.js is not served"
curl -fsS -o /dev/null "$base/src/app.js" || fail "the editor's modules are not served"
# The installed copy of web/ (no README.md in it), not the checkout's.
[ "$(curl -s -o /dev/null -w '%{http_code}' "$base/README.md")" = 404 ] || fail "serves the checkout's web/"
curl -fsS "$base/api/v1/model" | grep '"jawangle"' >/dev/null || fail "no model"
curl -fsS -X POST "$base/api/v1/render" -d '{"expression": "happy", "width": 64, "height": 64}' -o "$scratch/happy.png"
[ "$(head -c 4 "$scratch/happy.png" | od -An -c | tr -d ' ')" = "211PNG" ] || fail "no PNG from the installed tree"
echo "stages: ok"
