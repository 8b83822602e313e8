#!/usr/bin/env bash
# CTest's postgres fixture: starts a scratch PostgreSQL in a new directory of /tmp (where the
# unprivileged user it runs as can reach it, wherever the checkout is) and writes its URL to
# URL_FILE, with the directory beside it in URL_FILE.dir, and empties the response log beside
# it (api-responses-postgresql); stop undoes the first two.
#   tests/deploy/postgres_fixture.sh start|stop URL_FILE
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
file=${2:?usage: postgres_fixture.sh start|stop URL_FILE}
case "${1:-}" in
  start)
    if [ -f "$file.dir" ]; then "$root/script/lib/scratch-postgres" stop "$(cat "$file.dir")"; fi
    # The suite's answers on PostgreSQL are logged here, then checked against the OpenAPI document.
    rm -rf "$(dirname "$file")/api-responses-postgresql"
    mkdir -p "$(dirname "$file")/api-responses-postgresql"
    dir=$(mktemp -d /tmp/mien-postgres.XXXXXX)
    echo "$dir" > "$file.dir"
    "$root/script/lib/scratch-postgres" start "$dir" > "$file"
    echo "PostgreSQL for the tests: $(cat "$file")"
    ;;
  stop)
    if [ -f "$file.dir" ]; then "$root/script/lib/scratch-postgres" stop "$(cat "$file.dir")"; fi
    rm -f "$file" "$file.dir"
    ;;
  *) echo "usage: postgres_fixture.sh start|stop URL_FILE" >&2; exit 2 ;;
esac
