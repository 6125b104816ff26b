#!/usr/bin/env bash
# ctest web_viewer: a demo map, `sonomap view` on a free port, the Playwright test in headless
# Chromium (viewer.test.mjs), the server stopped with SIGTERM. A second folder holds the same map
# with a simulation (`sonomap simulate`, two receivers) and malformed simulation files, served by a
# second `sonomap view` for the overlay checks. Screenshots go to ARTIFACT_DIR.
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

# The simulation folder: the map's mesh and report (copies: a symlink out of the folder is 403),
# simulation.json, and malformed variants for ?simulation=map/bad-*.json.
sim="$work/sim"
mkdir -p "$sim"
cp "$map/map.glb" "$map/acoustics.json" "$sim/"
"$sonomap" simulate "$map/map.smap" --source 1.5,3,1.2 --receiver 4.5,4,1.2 --receiver 3,5.5,1.2 \
  --rays 2000 --duration 0.5 -o "$sim" >"$work/simulate.log" 2>&1 || { cat "$work/simulate.log"; exit 1; }
/usr/bin/python3 - "$sim" <<'PY'
import json, sys
from pathlib import Path
d = Path(sys.argv[1])
text = (d / "simulation.json").read_text()
(d / "bad-json.json").write_text(text[: len(text) // 2])
sim = json.loads(text)
missing = dict(sim)
del missing["receivers"]
(d / "bad-missing.json").write_text(json.dumps(missing))
nan = json.loads(text)
nan["pairs"][0]["parameters"]["t30_s"][0] = float("nan")
(d / "bad-nan.json").write_text(json.dumps(nan))  # a NaN token: not JSON
value = json.loads(text)
value["pairs"][0]["early_reflections"][1]["points"][0] = [1.0, None, 2.0]
(d / "bad-value.json").write_text(json.dumps(value))
PY
say "simulation in $sim ($(du -h "$sim/simulation.json" | cut -f1) simulation.json)"

servers=()
stop_servers() { for pid in "${servers[@]}"; do kill "$pid" 2>/dev/null || true; done; }
trap stop_servers EXIT
# start_server DIR NAME: `sonomap view DIR` on a free port; sets $url.
start_server() {
  "$sonomap" view "$1" --port 0 --web-dir "$web/dist" >"$work/$2-url.txt" 2>"$work/$2-server.log" &
  servers+=($!)
  for _ in $(seq 100); do
    [ -s "$work/$2-url.txt" ] && break
    kill -0 "$!" 2>/dev/null || { cat "$work/$2-server.log"; echo "web_viewer: sonomap view exited" >&2; exit 1; }
    sleep 0.1
  done
  url=$(head -n1 "$work/$2-url.txt")
  [[ $url == http://127.0.0.1:*/ ]] || { echo "web_viewer: unexpected URL line '$url'" >&2; exit 1; }
  say "sonomap view $1 serves $url"
}
start_server "$map" map
map_url=$url
start_server "$sim" sim
sim_url=$url

status=0
node "$here/viewer.test.mjs" --url "$map_url" --map-dir "$map" --web-dir "$web" \
  --screenshot "$artifacts/viewer.png" --sim-url "$sim_url" --sim-dir "$sim" || status=$?

trap - EXIT
for i in "${!servers[@]}"; do
  kill -TERM "${servers[$i]}"
  server_status=0
  wait "${servers[$i]}" || server_status=$?
  if [ "$server_status" -ne 0 ]; then
    echo "web_viewer: sonomap view exited with $server_status on SIGTERM" >&2
    cat "$work"/*-server.log
    status=1
  fi
done
say "done (browser test exit $status); screenshots in $artifacts"
exit "$status"
