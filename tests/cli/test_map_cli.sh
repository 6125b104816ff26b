#!/usr/bin/env bash
# Usage: test_map_cli.sh <sonomap binary> <shared folder>
# Runs `sonomap demo`, `map`, `info` and their error paths; every check prints ok/FAIL.
set -u
bin=$1
shared=$2
# shellcheck source=lib.sh source-path=SCRIPTDIR
. "$(dirname "$0")/lib.sh"  # tmp, check, expect_error, summary

# The embedded demo: needs nothing outside the repository.
"$bin" demo -o "$tmp/demo" --frames 60 --stride 4 >"$tmp/demo.txt" 2>/dev/null
check "demo exits 0" test $? -eq 0
for f in map.smap map.ply map_material.ply map_material.ot acoustics.json; do
  check "demo wrote $f" test -s "$tmp/demo/$f"
done
acc=$(sed -n 's/^voxel material accuracy vs ground truth: \([0-9.]*\)%.*/\1/p' "$tmp/demo.txt")
check "demo material accuracy >= 95% (got ${acc:-none})" awk -v a="${acc:-0}" 'BEGIN { exit !(a >= 95) }'
check "no temporary file left in the output" test -z "$(ls -A "$tmp/demo" | grep tmp)"
# The scan has holes (floor under the robot, ceiling): the envelope closes them (docs/acoustics.md).
within5() { awk -v e="${1:-100}" 'BEGIN { exit !(e >= -5 && e <= 5) }'; }
verr=$(sed -n 's/^volume: .*(envelope of floor, ceiling and walls.*error \([-+0-9.]*\)%$/\1/p' "$tmp/demo.txt")
check "demo envelope volume within 5% of the truth (got ${verr:-none})" within5 "$verr"
aerr=$(sed -n 's/^surface area: .* true: error \([-+0-9.]*\)%$/\1/p' "$tmp/demo.txt")
check "demo surface area within 5% of the truth (got ${aerr:-none})" within5 "$aerr"
"$bin" acoustics "$tmp/demo/map.smap" --json >"$tmp/acoustics.json"
check "acoustics uses the envelope" grep -q '"volume_method": "envelope"' "$tmp/acoustics.json"
# The chairs' seats hidden behind their backs are completed (11.0 % without on this short scan).
rerr=$(sed -n 's/^largest Sabine RT60 error: \([-+0-9.]*\)%$/\1/p' "$tmp/demo.txt")
check "demo Sabine RT60 within 7% of the closed form in every band (got ${rerr:-none})" \
  awk -v e="${rerr:-100}" 'BEGIN { exit !(e >= -7 && e <= 7) }'
check "acoustics completes hidden furniture" \
  grep -Eq '"inferred_object_cells": [1-9]' "$tmp/acoustics.json"
"$bin" acoustics "$tmp/demo/map.smap" --json --no-object-completion >"$tmp/acoustics_nc.json"
check "acoustics --no-object-completion adds no furniture" \
  grep -q '"inferred_object_cells": 0' "$tmp/acoustics_nc.json"
"$bin" acoustics "$tmp/demo/map.smap" --json --no-envelope >"$tmp/acoustics_off.json"
check "acoustics --no-envelope keeps the observed free volume" \
  grep -q '"volume_method": "observed_free"' "$tmp/acoustics_off.json"

"$bin" info "$tmp/demo/map.smap" >"$tmp/info.txt"
check "info exits 0" test $? -eq 0
check "info prints resolution" grep -q "^resolution      0.0500 m" "$tmp/info.txt"
check "info lists wall voxels" grep -q "wall         concrete" "$tmp/info.txt"

# Bad input: clear errors naming the problem, non-zero exit.
check "missing dataset" expect_error "/no/such/dataset" "$bin" map /no/such/dataset -o "$tmp/x" --no-labels
check "bad --frames" expect_error "--frames '5:2'" "$bin" map synthetic:office:4 -o "$tmp/x" --frames 5:2 --no-labels
check "bad --resolution" expect_error "resolution" "$bin" map synthetic:office:4 -o "$tmp/x" --resolution 0 --no-labels
check "bad --stride" expect_error "--stride" "$bin" map synthetic:office:4 -o "$tmp/x" --stride 0 --no-labels
check "missing map file" expect_error "nope.smap" "$bin" info "$tmp/nope.smap"
head -c 1000 "$tmp/demo/map.smap" >"$tmp/cut.smap"
check "truncated map file" expect_error "truncated" "$bin" info "$tmp/cut.smap"
printf 'ply\nformat ascii 1.0\n' >"$tmp/bad.smap"
check "foreign file" expect_error "not a sonomap map file" "$bin" info "$tmp/bad.smap"

# Geometry-only mapping of a synthetic sequence writes every output.
"$bin" map synthetic:office:6 -o "$tmp/syn" --stride 4 --no-labels >/dev/null 2>&1
check "map synthetic exits 0" test $? -eq 0
for f in map.smap map.ply map_material.ply map.ot map_material.ot; do
  check "map wrote $f" test -s "$tmp/syn/$f"
done

# Real data, if ../shared is there (required in CI).
data="$shared/data/7scenes-redkitchen"
if [ -d "$data" ]; then
  "$bin" map "$data" -o "$tmp/kitchen" --frames 0:3 --stride 4 --no-labels >"$tmp/kitchen.txt" 2>&1
  check "map 7-Scenes exits 0" test $? -eq 0
  check "map 7-Scenes reports 3 frames" grep -q "^mapped 3 of 3 frames" "$tmp/kitchen.txt"
  check "map without labels says why there is no acoustic report" \
    grep -q "acoustics.json not written: acoustics: no surface has a known material" "$tmp/kitchen.txt"
elif [ "${CI:-}" = "true" ]; then
  check "../shared/data/7scenes-redkitchen present in CI" false
else
  echo "skip 7-Scenes checks: $data not found"
fi

summary cli
