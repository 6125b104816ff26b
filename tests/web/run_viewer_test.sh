#!/usr/bin/env bash
# ctest web_viewer: a demo map, `sonomap view` on a free port, the Playwright test in headless
# Chromium (viewer.test.mjs), the server stopped with SIGTERM. Screenshots go to ARTIFACT_DIR.
# Usage: run_viewer_test.sh SONOMAP WEB_DIR ARTIFACT_DIR WORK_DIR
# Missing chromium, node or web/node_modules: exit 77 (ctest skip), or fail when CI=true.
set -euo pipefail
sonomap=$1 web=$2 artifacts=$3 work=$4
here=$(cd "$(dirname "$0")" && pwd)
start=$EPOCHREALTIME
elapsed() { awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }
say() { echo "web_viewer [$(elapsed) s]: $*"; }

unavailable() {
  if [ "${CI:-}" = true ]; then
    echo "web_viewer: FAIL: $1 (CI=true: the web test must run; scripts/setup installs it)" >&2
    exit 1
  fi
  echo "web_viewer: SKIP: $1 (scripts/setup installs it)"
  exit 77
}
[ -x "${CHROMIUM:-/usr/bin/chromium}" ] || unavailable "no ${CHROMIUM:-/usr/bin/chromium} (apt-get install chromium)"
command -v node >/dev/null || unavailable "no node (apt-get install nodejs npm)"
[ -f "$web/node_modules/playwright-core/package.json" ] || unavailable "no $web/node_modules (cd web && npm ci)"

# The viewer under test must be the current source: rebuild dist/ when a source is newer.
if [ ! -f "$web/dist/index.html" ] ||
  [ -n "$(find "$web/src" "$web/index.html" "$web/vite.config.js" "$web/package.json" -newer "$web/dist/index.html" -print -quit)" ]; then
  say "building the viewer (npm run build)"
  (cd "$web" && npm run build --silent) >"$work.build.log" 2>&1 || { cat "$work.build.log"; exit 1; }
fi

rm -rf "$work"
mkdir -p "$work" "$artifacts"
map="$work/demo"
"$sonomap" demo -o "$map" --frames 60 >"$work/demo.log" 2>&1 || { cat "$work/demo.log"; exit 1; }
if [ ! -f "$map/map.glb" ]; then
  "$sonomap" acoustics "$map/map.smap" --mesh "$map/map.glb" --report "$map/acoustics.json" >"$work/acoustics.log" 2>&1 ||
    { cat "$work/acoustics.log"; exit 1; }
fi
say "demo map in $map ($(du -h "$map/map.glb" | cut -f1) map.glb)"

"$sonomap" view "$map" --port 0 --web-dir "$web/dist" >"$work/url.txt" 2>"$work/server.log" &
server=$!
stop_server() { kill "$server" 2>/dev/null || true; }
trap stop_server EXIT
for _ in $(seq 100); do
  [ -s "$work/url.txt" ] && break
  kill -0 "$server" 2>/dev/null || { cat "$work/server.log"; echo "web_viewer: sonomap view exited" >&2; exit 1; }
  sleep 0.1
done
url=$(head -n1 "$work/url.txt")
[[ $url == http://127.0.0.1:*/ ]] || { echo "web_viewer: unexpected URL line '$url'" >&2; exit 1; }
say "sonomap view serves $url"

status=0
node "$here/viewer.test.mjs" --url "$url" --map-dir "$map" --web-dir "$web" \
  --screenshot "$artifacts/viewer.png" || status=$?

kill -TERM "$server"
server_status=0
wait "$server" || server_status=$?
trap - EXIT
if [ "$server_status" -ne 0 ]; then
  echo "web_viewer: sonomap view exited with $server_status on SIGTERM" >&2
  cat "$work/server.log"
  status=1
fi
say "done (browser test exit $status); screenshots in $artifacts"
exit "$status"
