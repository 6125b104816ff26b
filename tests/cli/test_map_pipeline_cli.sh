#!/usr/bin/env bash
# Usage: test_map_pipeline_cli.sh <sonomap binary>
# `sonomap map` end to end on the built-in synthetic office (needs nothing outside the repo):
# YAML config and flag precedence, every output, real-time mode, guards, and crash safety: a run
# killed with SIGKILL and resumed gives the same map file, byte for byte, as an uninterrupted run,
# and no partial file ever sits under a final name.
set -u
bin=$1
# shellcheck source=lib.sh source-path=SCRIPTDIR
. "$(dirname "$0")/lib.sh"  # tmp, check, expect_error, summary
# Also kill the background run of the SIGKILL test if the script stops while it runs.
trap 'kill -9 $pid 2>/dev/null; rm -rf "$tmp"' EXIT
pid=
# Every file under a final name in <dir> is complete: maps load, PNGs and GLBs have their magic.
all_complete() {
  local dir=$1 f
  for f in "$dir"/*.smap; do
    [ -e "$f" ] || continue
    "$bin" info "$f" >/dev/null 2>&1 || { echo "  incomplete: $f"; return 1; }
  done
  for f in "$dir"/*.png; do
    [ -e "$f" ] || continue
    is_png "$f" || { echo "  bad png: $f"; return 1; }
  done
  return 0
}

data=synthetic:office:40
common=(--no-labels --stride 4 --max-depth 10)

# Config file + flags: the flag wins, the file's other values stay.
cat >"$tmp/run.yaml" <<'YAML'
map:
  resolution_m: 0.1
  threads: 1
output:
  render_width_px: 320
  render_height_px: 240
YAML
"$bin" map "$data" -o "$tmp/cfg" --config "$tmp/run.yaml" --resolution 0.08 "${common[@]}" --print-config >"$tmp/cfg.txt"
check "--print-config exits 0" test $? -eq 0
check "flag overrides the file (resolution 0.08)" grep -q "resolution_m: 0.08" "$tmp/cfg.txt"
check "file value kept (threads 1)" grep -q "threads: 1" "$tmp/cfg.txt"
check "file value kept (render width 320)" grep -q "render_width_px: 320" "$tmp/cfg.txt"
check "--no-labels reaches the config" grep -q "enabled: false" "$tmp/cfg.txt"

# Flags of each kind (a choice, a list, an off flag, a number) set the key the table names.
"$bin" map "$data" -o "$tmp/cfg" --rays voxel --render-frames 1,2 --no-crf --crf-position-weight 2.5 \
  --print-config >"$tmp/flags.txt"
check "--rays sets map.rays" grep -qx "  rays: voxel" "$tmp/flags.txt"
check "--render-frames sets output.render_frames" grep -qx "  render_frames: \[1, 2\]" "$tmp/flags.txt"
check "--no-crf sets perception.crf" grep -qx "  crf: false" "$tmp/flags.txt"
check "--crf-position-weight sets its key" grep -qx "  crf_position_weight: 2.5" "$tmp/flags.txt"
# sonomap config --check shows the same config as a run with that file.
"$bin" config --check "$tmp/run.yaml" >"$tmp/checked.txt"
check "config --check exits 0" test $? -eq 0
check "config --check equals map --print-config" \
  bash -c "'$bin' map '$data' -o '$tmp/x' --config '$tmp/run.yaml' --print-config | cmp -s - '$tmp/checked.txt'"
check "config (the example) reads back as the defaults" \
  bash -c "'$bin' config >'$tmp/example.yaml' && '$bin' config --check '$tmp/example.yaml' | cmp -s - <('$bin' map '$data' -o '$tmp/x' --print-config)"

printf 'map:\n  resolution_m: 0.1\n  resolutoin: 0.2\n' >"$tmp/typo.yaml"
check "unknown config key names file:line:column" \
  expect_error "typo.yaml:3:3: unknown key 'map.resolutoin'" "$bin" map "$data" -o "$tmp/x" --config "$tmp/typo.yaml"
printf 'map:\n  threads: many\n' >"$tmp/type.yaml"
check "wrong type names the key" \
  expect_error "map.threads: expected an integer, got 'many'" "$bin" map "$data" -o "$tmp/x" --config "$tmp/type.yaml"
check "missing config file" expect_error "nope.yaml" "$bin" map "$data" -o "$tmp/x" --config "$tmp/nope.yaml"
check "bad flag value names the flag" expect_error "(--stride)" "$bin" map "$data" -o "$tmp/x" --stride 0

# Offline run: every output.
"$bin" map "$data" -o "$tmp/off" --config "$tmp/run.yaml" "${common[@]}" >"$tmp/off.txt" 2>"$tmp/off.err"
check "offline map exits 0" test $? -eq 0
for f in map.smap map.ply map_material.ply map.ot map_material.ot map.glb acoustics.json map_color.png map_material.png config.yaml; do
  check "offline wrote $f" test -s "$tmp/off/$f"
done
check "no checkpoint left after a finished run" test ! -e "$tmp/off/checkpoint.yaml"
check "timing summary printed" grep -q "integration (ray casting)" "$tmp/off.txt"
check "peak memory printed" grep -q "peak process memory" "$tmp/off.txt"
check "config.yaml reproduces the run" \
  bash -c "'$bin' map '$data' -o '$tmp/x' --config '$tmp/off/config.yaml' --print-config | cmp -s - <(grep -v '^#' '$tmp/off/config.yaml')"

# Same input, same map, bit for bit (offline is deterministic, also with 2 threads).
"$bin" map "$data" -o "$tmp/off2" --config "$tmp/run.yaml" "${common[@]}" --threads 2 --no-renders --mesh none >/dev/null 2>&1
check "offline map is bit-identical across runs and thread counts" cmp -s "$tmp/off/map.smap" "$tmp/off2/map.smap"

# Real-time mode (as fast as possible, so no frame is dropped on a loaded machine).
"$bin" map "$data" -o "$tmp/rt" --config "$tmp/run.yaml" "${common[@]}" --realtime --rate 0 >"$tmp/rt.txt" 2>&1
check "real-time map exits 0" test $? -eq 0
check "real-time reports frames and keyframes" grep -q "real-time: 40 of 40 frames integrated (0 dropped" "$tmp/rt.txt"
check "real-time wrote map.smap" test -s "$tmp/rt/map.smap"

# Guards: a clear error instead of exhausting memory.
check "memory guard" expect_error "above the limit of 0.01 MiB (map.max_memory_mib)" \
  "$bin" map "$data" -o "$tmp/guard" "${common[@]}" --max-memory 0.01
printf 'map:\n  extent_m: [0, 0, 0, 1, 1, 1]\n' >"$tmp/extent.yaml"
check "extent guard" expect_error "lies outside the map extent" \
  "$bin" map "$data" -o "$tmp/guard2" "${common[@]}" --config "$tmp/extent.yaml"

# Crash safety. Reference: an uninterrupted run with checkpoints every 5 frames.
run=(map synthetic:office:120 --no-labels --stride 2 --max-depth 10 --resolution 0.05 --threads 1
  --checkpoint-every 5 --no-renders)
"$bin" "${run[@]}" -o "$tmp/whole" >/dev/null 2>&1
check "uninterrupted run exits 0" test $? -eq 0
# Killed run: SIGKILL once a few checkpoints exist, then resume.
"$bin" "${run[@]}" -o "$tmp/killed" >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 600); do
  n=$(sed -n 's/^next_position: //p' "$tmp/killed/checkpoint.yaml" 2>/dev/null)
  [ -n "$n" ] && [ "$n" -ge 15 ] && break
  sleep 0.05
done
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
killed_at=$(sed -n 's/^next_position: //p' "$tmp/killed/checkpoint.yaml" 2>/dev/null)
check "killed mid-run with a checkpoint (next frame ${killed_at:-none} of 120)" \
  bash -c "[ -n '$killed_at' ] && [ '$killed_at' -lt 120 ]"
check "no final map yet" test ! -e "$tmp/killed/map.smap"
check "every file under a final name is complete after SIGKILL" all_complete "$tmp/killed"
check "restarting without --resume refuses to overwrite the checkpoint" \
  expect_error "pass --resume to continue it" "$bin" "${run[@]}" -o "$tmp/killed"
check "resume with other options is refused" \
  expect_error "the options differ from the interrupted run's" "$bin" "${run[@]}" -o "$tmp/killed" --resume --max-range 3
"$bin" "${run[@]}" -o "$tmp/killed" --resume >"$tmp/resume.txt" 2>&1
check "resume exits 0" test $? -eq 0
check "resume says where it continues" grep -q "resuming at frame position $killed_at" "$tmp/resume.txt"
check "resumed map is bit-identical to the uninterrupted one" cmp -s "$tmp/whole/map.smap" "$tmp/killed/map.smap"
check "checkpoint removed after the resumed run" test ! -e "$tmp/killed/checkpoint.yaml"
check "no temporary file left" test -z "$(ls -A "$tmp/killed" | grep '\.tmp\.')"
check "resume without a checkpoint" expect_error "no checkpoint to resume from" "$bin" "${run[@]}" -o "$tmp/whole" --resume

# A failure while the outputs are written (here map.glb is a folder; a full disk ends alike) after
# the last checkpoint: --resume writes the outputs without mapping again.
short=(map synthetic:office:10 --no-labels --stride 4 --max-depth 10 --threads 1 --checkpoint-every 5
  --no-renders)
mkdir -p "$tmp/final/map.glb"
"$bin" "${short[@]}" -o "$tmp/final" >/dev/null 2>&1
check "a run whose output writing fails exits 1 and keeps its checkpoint" \
  test $? -eq 1 -a -e "$tmp/final/checkpoint.yaml"
rmdir "$tmp/final/map.glb"
"$bin" "${short[@]}" -o "$tmp/final" --resume >"$tmp/final.txt" 2>&1
check "resume after a failure in the final writes finishes the outputs" \
  bash -c 'test -s "$0/map.glb" && test -s "$0/acoustics.json" && test ! -e "$0/checkpoint.yaml"' "$tmp/final"
check "... saying that only the outputs were left" grep -q "outputs written only" "$tmp/final.txt"
"$bin" "${short[@]}" -o "$tmp/short" >/dev/null 2>&1
check "... and its map equals an uninterrupted run's" cmp -s "$tmp/short/map.smap" "$tmp/final/map.smap"

# A second run into a folder that a live run is writing is refused (no mixed outputs).
"$bin" "${run[@]}" -o "$tmp/busy" >/dev/null 2>&1 &
busy=$!
for _ in $(seq 100); do [ -s "$tmp/busy/.sonomap-lock" ] && break; sleep 0.05; done
check "a second writer into a busy folder is refused, naming the first" \
  expect_error "is being written by another sonomap run (pid $busy)" "$bin" "${short[@]}" -o "$tmp/busy"
wait "$busy"
check "... and the first run finishes" test -s "$tmp/busy/map.smap"

# A frame figure for a frame that is not mapped is named, not skipped silently (needs a model).
"$bin" map synthetic:office:3 --stride 4 --max-depth 10 --no-renders --render-frames 1,9999 \
  -o "$tmp/rf" >/dev/null 2>"$tmp/rf.err"
# Frame figures need a segmentation model: CI has ../shared/models; a fresh clone may have none.
if [ -s "$tmp/rf/frames/frame_000001.png" ] || [ "${CI:-}" = true ]; then
  check "--render-frames 9999: a warning names the frame" \
    grep -q "render_frames 9999: no frame with that number was mapped" "$tmp/rf.err"
  check "... and frame 1 is rendered" test -s "$tmp/rf/frames/frame_000001.png"
else
  echo "skip --render-frames warning: no segmentation model installed"
fi

# A new run clears the outputs an earlier run left that it does not write itself.
mkdir -p "$tmp/old/frames"
echo stale >"$tmp/old/acoustics.json"
echo stale >"$tmp/old/frames/frame_000003.png"
echo mine >"$tmp/old/notes.txt"
printf 'output:\n  acoustics: false\n' >"$tmp/noacoustics.yaml"
"$bin" "${short[@]}" -o "$tmp/old" --config "$tmp/noacoustics.yaml" >"$tmp/old.txt" 2>&1
check "an earlier run's report and frame figures are removed" \
  bash -c 'test ! -e "$0/acoustics.json" && test ! -e "$0/frames/frame_000003.png"' "$tmp/old"
check "... other files stay" test -s "$tmp/old/notes.txt"
chmod 555 "$tmp/old"
if [ "$(id -u)" -ne 0 ]; then
  check "a read-only output folder is refused before mapping" \
    expect_error "cannot write to the output folder: Permission denied" "$bin" "${short[@]}" -o "$tmp/old"
fi
chmod 755 "$tmp/old"

summary
