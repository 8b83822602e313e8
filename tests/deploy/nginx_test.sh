#!/usr/bin/env bash
# Debian's nginx on loopback, configured with docker/nginx (the compose profile's configuration:
# only the upstream address and the listen port are this test's), in front of a real `mien
# serve`. API calls go through it, an event stream and an export download among them.
#   tests/deploy/nginx_test.sh MIEN_BINARY
set -euo pipefail
# (grep without -q below: -q stops reading at the first match, and curl, cut off, fails the pipe.)
root=$(cd "$(dirname "$0")/../.." && pwd)
mien=${1:?usage: nginx_test.sh MIEN_BINARY}
t=$(mktemp -d)
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$t"' EXIT
fail() { echo "FAIL: $*" >&2; [ -f "$t/error.log" ] && tail -5 "$t/error.log" >&2; exit 1; }
free_port() { node -e "const s=require('net').createServer().listen(0,'127.0.0.1',()=>{console.log(s.address().port);s.close()})"; }
json() { node -e "console.log(JSON.parse(require('fs').readFileSync(0))$1)"; }

"$mien" serve --port 0 --data "$t/data" > "$t/mien.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do grep -q "listening on" "$t/mien.log" && break; sleep 0.1; done
mien_port=$(sed -n 's/.*listening on http:\/\/127.0.0.1:\([0-9]*\).*/\1/p' "$t/mien.log" | head -1)
[ -n "$mien_port" ] || fail "mien did not start"

proxy_port=$(free_port)
sed "s/server mien:8080;/server 127.0.0.1:$mien_port;/" "$root/docker/nginx/upstream.conf" > "$t/upstream.conf"
sed "s/listen 80;/listen 127.0.0.1:$proxy_port;/" "$root/docker/nginx/mien.conf" > "$t/mien.conf"
grep -q "127.0.0.1:$mien_port" "$t/upstream.conf" || fail "upstream.conf changed shape"
grep -q "127.0.0.1:$proxy_port" "$t/mien.conf" || fail "mien.conf changed shape"
mkdir -p "$t/tmp"
cat > "$t/nginx.conf" <<CONF
daemon off;
worker_processes 1;
pid $t/nginx.pid;
error_log $t/error.log warn;
events {}
http {
  access_log $t/access.log;
  client_body_temp_path $t/tmp/body;
  proxy_temp_path $t/tmp/proxy;
  fastcgi_temp_path $t/tmp/fastcgi;
  uwsgi_temp_path $t/tmp/uwsgi;
  scgi_temp_path $t/tmp/scgi;
  include $t/upstream.conf;
  include $t/mien.conf;
}
CONF
nginx -t -q -c "$t/nginx.conf" -e "$t/error.log" || fail "nginx -t"
nginx -c "$t/nginx.conf" -e "$t/error.log" &
pids+=($!)
base=http://127.0.0.1:$proxy_port
for _ in $(seq 100); do curl -fs "$base/api/v1/health" >/dev/null 2>&1 && break; sleep 0.1; done

curl -fsS "$base/api/v1/health" | grep '"ok"' >/dev/null || fail "health through nginx"
curl -fsS "$base/" | grep '<title>Mien' >/dev/null || fail "the editor through nginx"
# JSON is gzipped.
curl -fsS -H 'Accept-Encoding: gzip' -D "$t/headers" -o "$t/model.gz" "$base/api/v1/model"
grep -qi '^content-encoding: gzip' "$t/headers" || fail "JSON is not gzipped"
gzip -dc "$t/model.gz" | grep '"jawangle"' >/dev/null || fail "the gzipped model"

session=$(curl -fsS -X POST "$base/api/v1/sessions" -d '{"parameters": {"smile": 0.2}}')
id=$(echo "$session" | json .id)
auth="Authorization: Bearer $(echo "$session" | json .token)"
s=$base/api/v1/sessions/$id

# An event stream through nginx: the change arrives while the stream is open.
curl -sS -N -H "$auth" --max-time 4 "$s/events" > "$t/events" 2>/dev/null &
events=$!
sleep 1
curl -fsS -H "$auth" -X PATCH "$s/parameters" -d '{"jawangle": 12}' >/dev/null
wait "$events" || true
grep -q '^event: hello' "$t/events" || fail "no hello event through nginx"
grep -q '^event: change' "$t/events" || fail "the change event did not come through nginx"

# The live channel through nginx: the Node example client speaks and hears the whole sentence,
# and a page of the proxy's own origin may open the WebSocket (its Host keeps the port).
NODE_PATH="$root/tests/node_modules" node "$root/docs/live/client.mjs" --url "$base" --session "$id" \
  --token="$(echo "$session" | json .token)" --text "Through the proxy." --quiet > "$t/live" 2>&1 ||
  fail "the live client through nginx: $(cat "$t/live")"
grep -E '^closed 1000: [0-9]+ frames, (0\.[5-9]|[1-9])[0-9.]* s of audio' "$t/live" >/dev/null ||
  fail "the live stream through nginx: $(cat "$t/live")"
# Audio in through nginx: a recording sent as a microphone sends it moves the mouth.
NODE_PATH="$root/tests/node_modules" node "$root/docs/live/client.mjs" --url "$base" --session "$id" \
  --token="$(echo "$session" | json .token)" --audio "$root/tests/data/speech/hello.wav" --quiet > "$t/heard" 2>&1 ||
  fail "the live client's audio through nginx: $(cat "$t/heard")"
grep -E '^closed 1000: [0-9]+ frames, .* jaw [0-9.-]+\.\.([4-9]|[1-9][0-9])' "$t/heard" >/dev/null ||
  fail "audio heard through nginx did not move the mouth: $(cat "$t/heard")"
NODE_PATH="$root/tests/node_modules" node -e '
  const WebSocket = require("ws");
  const [base, id, token] = process.argv.slice(1);
  const ws = new WebSocket(base.replace("http", "ws") + "/api/v1/sessions/" + id + "/live",
                           ["mien.live.v1", "bearer." + token], { origin: base });
  ws.on("message", (m) => { if (JSON.parse(m).type === "ready") { ws.close(); process.exit(0); } });
  ws.on("unexpected-response", (_, r) => { console.error("refused", r.statusCode); process.exit(1); });
  ws.on("error", (e) => { console.error(e.message); process.exit(1); });
  setTimeout(() => { console.error("no ready"); process.exit(1); }, 5000);
' "$base" "$id" "$(echo "$session" | json .token)" || fail "a page of the proxy's origin could not open the live channel"

# An export, polled and downloaded through nginx.
curl -fsS -H "$auth" -X POST "$s/keyframes" -d '{"frame": 0}' >/dev/null
curl -fsS -H "$auth" -X POST "$s/keyframes" -d '{"frame": 12, "parameters": {"jawangle": 20}}' >/dev/null
job=$(curl -fsS -H "$auth" -X POST "$s/exports" -d '{"format": "gif", "width": 96, "height": 96}' | json .id)
for _ in $(seq 200); do
  curl -fsS -H "$auth" "$base/api/v1/jobs/$job" | grep '"state":"done"' >/dev/null && break
  sleep 0.1
done
curl -fsS -H "$auth" -o "$t/export.gif" "$base/api/v1/jobs/$job/result"
[ "$(head -c 6 "$t/export.gif")" = GIF89a ] || fail "the export download is not a GIF"

# The limits: a body over 1 MiB is refused by nginx, so are huge headers; errors stay JSON
# when mien gives them.
head -c 1100000 /dev/zero | tr '\0' ' ' > "$t/big.json"
[ "$(curl -s -o /dev/null -w '%{http_code}' -H "$auth" -X PUT "$s/animation" --data-binary @"$t/big.json")" = 413 ] ||
  fail "a 1.1 MB body was not refused"
long=$(head -c 9000 /dev/zero | tr '\0' 'x')
[ "$(curl -s -o /dev/null -w '%{http_code}' -H "X-Long: $long" "$base/api/v1/health")" = 400 ] ||
  fail "a 9 KB header was not refused"
curl -s -H "$auth" -X PATCH "$s/parameters" -d '{"jawangle": 99}' | grep '"pointer":"/jawangle"' >/dev/null ||
  fail "mien's problem body did not come through"
echo "nginx: ok"
