#!/usr/bin/env bash
# script/test runs the suite with PATH limited to what a fresh Debian 12 machine has after
# script/bootstrap (script/lib/provided-path). This checks that limit: what the tests and the
# README's commands call is in it, and a program that no bootstrap package brings is not.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$root/script/lib/provided-path" "$dir/bin" >/dev/null
for program in bash sh env curl node npm git cmake ctest ninja chromium nginx sqlite3 oiiotool ffprobe ffmpeg; do
  [ -x "$dir/bin/$program" ] || fail "$program is missing from what bootstrap provides"
done
# A program installed by hand outside any package (as on this machine under /usr/local/bin)
# is not provided; nor is one from a package bootstrap does not name.
for program in /usr/local/bin/*; do
  [ -f "$program" ] || continue
  dpkg -S "$program" >/dev/null 2>&1 && continue
  [ ! -e "$dir/bin/$(basename "$program")" ] || fail "$(basename "$program") (installed by hand) counts as provided"
done
# clang (script/fuzz installs it, the tests never call it) is not provided even where it is
# installed.
listed=$("$root/script/bootstrap" --list)
if dpkg-query -W -f='${Status}' clang 2>/dev/null | grep -q "install ok installed" && ! grep -qx clang <<<"$listed"; then
  [ ! -e "$dir/bin/clang" ] || fail "clang counts as provided though bootstrap does not install it"
fi
# The suite itself runs under that limit when script/test starts it.
if [ -n "${MIEN_PROVIDED_PATH:-}" ]; then
  [ "$PATH" = "$MIEN_PROVIDED_PATH" ] || fail "the suite runs with PATH=$PATH, not the provided one"
fi
echo "provided-path: ok ($(ls "$dir/bin" | wc -l) programs)"
