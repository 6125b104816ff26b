#!/usr/bin/env bash
# Usage: test_eval_cli.sh <sonomap binary> <shared folder>
# `sonomap eval labels` / `eval stability`: exact scores on the synthetic office (oracle and a known
# corruption), errors for bad ground truth, and on the real NYUv2 dev frames (../shared): the
# default map at least 83 % voxel accuracy and mIoU 0.5 and the CRF at least one point above no CRF.
set -u
bin=$1
shared=$2
# shellcheck source=lib.sh source-path=SCRIPTDIR
. "$(dirname "$0")/lib.sh"  # tmp, check, expect_error, png, summary
cd "$tmp" || exit 1

# json <file> <python expression over j>: evaluates it on the JSON of the file's last line.
json() {
  python3 -c 'import json,sys; j=json.loads(open(sys.argv[1]).read().strip().splitlines()[-1]); print(eval(sys.argv[2]))' "$1" "$2"
}

# Oracle labels: the map loses nothing, every scored voxel is right.
"$bin" eval labels synthetic:office:8 --oracle --stride 2 >oracle.txt 2>oracle.err
check "oracle: exit 0" [ $? -eq 0 ]
check "oracle: voxel accuracy 1" [ "$(json oracle.txt 'j["voxels"]["accuracy"]')" = "1.0" ]
check "oracle: voxels scored" [ "$(json oracle.txt 'j["voxels"]["count"] > 1000')" = "True" ]
check "oracle: confusion table printed" grep -q "truth \\\\ pred" oracle.txt

# A corruption that calls every floor point wall and keeps the rest: floor recall 0, wall 1.
python3 - >swap.json <<'PY'
import json
rows = [[0] * 9 for _ in range(8)]
for c in range(8):
    rows[c][c] = 10
rows[1] = [10] + [0] * 8
print(json.dumps({"points": {"confusion": rows}}))
PY
"$bin" eval labels synthetic:office:8 --corrupt swap.json --stride 2 >swap.txt 2>/dev/null
check "corrupt: floor recall 0" [ "$(json swap.txt 'j["voxels"]["recall"]["floor"]')" = "0.0" ]
check "corrupt: wall recall 1" [ "$(json swap.txt 'j["voxels"]["recall"]["wall"]')" = "1.0" ]
check "corrupt: points follow the matrix" [ "$(json swap.txt 'j["points"]["confusion"][1][1]')" = "0" ]
check "score-as floor=wall undoes it" [ "$("$bin" eval labels synthetic:office:8 --corrupt swap.json --stride 2 --score-as wall=floor 2>/dev/null | tail -1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["voxels"]["recall"]["floor"])')" = "1.0" ]

# Stability: a map against itself changes nothing; against a longer run it is counted.
"$bin" map synthetic:office:6 -o m6 --no-labels --stride 4 --no-renders --mesh none >/dev/null 2>&1
"$bin" eval stability m6/map.smap m6/map.smap >same.txt 2>&1
check "stability: a map equals itself" [ "$(json same.txt 'j["changed"]')" = "0" ]
check "stability: bad file names the file" expect_error "nope.smap" "$bin" eval stability nope.smap m6/map.smap

# Bad ground truth: a one-frame TUM folder with label images of the wrong kind.
tum() {  # tum <folder>: 32x24 frame, depth 1 m, labels 0
  rm -rf "$1"
  mkdir -p "$1/rgb" "$1/depth" "$1/labels"
  png "$1/rgb/1.png" 32 24 8 3 120
  png "$1/depth/1.png" 32 24 16 1 5000
  png "$1/labels/1.png" 32 24 8 1 0
  printf '1.0 rgb/1.png\n' >"$1/rgb.txt"
  printf '1.0 depth/1.png\n' >"$1/depth.txt"
  printf '0.95 0 0 0 0 0 0 1\n1.05 0 0 0 0 0 0 1\n' >"$1/groundtruth.txt"
  printf '30 0 15.5\n0 30 11.5\n0 0 1\n' >"$1/camera-intrinsics.txt"
}
tum ok
"$bin" eval labels ok --oracle >ok.txt 2>&1
check "tiny TUM folder: oracle accuracy 1" [ "$(json ok.txt 'j["voxels"]["accuracy"]')" = "1.0" ]
tum size && png size/labels/1.png 16 12 8 1 0
check "label image of the wrong size" expect_error "size/labels/1.png" "$bin" eval labels size --oracle
tum value && png value/labels/1.png 32 24 8 1 9
check "label value 9" expect_error "value/labels/1.png" "$bin" eval labels value --oracle
tum missing && rm missing/labels/1.png
check "missing label file names it" expect_error "missing/labels/1.png" "$bin" eval labels missing --oracle
tum none && rm -r none/labels
check "no ground truth at all" expect_error "neither labels.txt nor a labels/ folder" "$bin" eval labels none --oracle
check "not a TUM folder" expect_error "needs ground-truth label images" "$bin" eval labels "$tmp" --oracle
check "bad --score-as" expect_error "--score-as 'door'" "$bin" eval labels ok --oracle --score-as door
check "--corrupt from a device ends at once" expect_error "/dev/zero: not a regular file" timeout 10 "$bin" eval labels ok --corrupt /dev/zero
check "bad --corrupt file" expect_error "not a \`sonomap eval labels\` JSON" "$bin" eval labels ok --corrupt ok/rgb.txt

# The real NYUv2 dev frames: the targets the defaults were chosen for.
dev="$shared/data/nyuv2-dev"
if [ -d "$dev/train0" ] && "$bin" models list 2>/dev/null | grep -q "mosaic_r3"; then
  frames=("$dev"/train?)
  "$bin" eval labels "${frames[@]}" --max-depth 10 --score-as door=wall >dev.txt 2>dev.err
  check "dev: exit 0" [ $? -eq 0 ]
  "$bin" eval labels "${frames[@]}" --max-depth 10 --score-as door=wall --no-crf >nocrf.txt 2>/dev/null
  echo "  dev voxel accuracy: $(json dev.txt 'round(100 * j["voxels"]["accuracy"], 2)') % (no CRF $(json nocrf.txt 'round(100 * j["voxels"]["accuracy"], 2)') %), mIoU $(json dev.txt 'round(j["voxels"]["mean_iou"], 3)')"
  check "dev: voxel accuracy >= 83 %" [ "$(json dev.txt 'j["voxels"]["accuracy"] >= 0.83')" = "True" ]
  check "dev: voxel mIoU >= 0.5" [ "$(json dev.txt 'j["voxels"]["mean_iou"] >= 0.5')" = "True" ]
  check "dev: CRF >= no CRF + 1 point" [ "$(json dev.txt "j['voxels']['accuracy'] >= $(json nocrf.txt 'j["voxels"]["accuracy"]') + 0.01")" = "True" ]
  check "dev: points at least the network's pixels" [ "$(json dev.txt 'j["points"]["accuracy"] >= j["network_pixels"]["accuracy"]')" = "True" ]
elif [ "${CI:-}" = "true" ]; then
  fail "../shared/data/nyuv2-dev and an installed model present in CI"
else
  echo "skip: real-frame checks need ../shared/data/nyuv2-dev and a model (scripts/setup)"
fi

summary "eval"
