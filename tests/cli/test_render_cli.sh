#!/usr/bin/env bash
# Usage: test_render_cli.sh <sonomap binary>
# `sonomap render` on a demo map and `sonomap render-frames` on the synthetic office (ground
# truth, no model needed): files, image sizes, and error paths; every check prints ok/FAIL.
set -u
bin=$1
# shellcheck source=lib.sh source-path=SCRIPTDIR
. "$(dirname "$0")/lib.sh"  # tmp, check, expect_error, summary
# png_size <file>: "WIDTHxHEIGHT" from the IHDR chunk, empty if not a PNG.
png_size() {
  is_png "$1" || return 0
  local w h
  w=$(od -An -tu1 -j16 -N4 "$1" | awk '{ print $1 * 16777216 + $2 * 65536 + $3 * 256 + $4 }')
  h=$(od -An -tu1 -j20 -N4 "$1" | awk '{ print $1 * 16777216 + $2 * 65536 + $3 * 256 + $4 }')
  echo "${w}x${h}"
}

"$bin" demo -o "$tmp/demo" --frames 30 --stride 4 >/dev/null 2>&1
check "demo exits 0" test $? -eq 0
map="$tmp/demo/map.smap"

"$bin" render "$map" -o "$tmp/r" --size 320x240 >"$tmp/render.txt" 2>&1
check "render exits 0" test $? -eq 0
check "render wrote map_color.png" test -s "$tmp/r/map_color.png"
check "render wrote map_material.png" test -s "$tmp/r/map_material.png"
size=$(png_size "$tmp/r/map_material.png")
width=${size%x*}
height=${size#*x}
check "material render is 320 wide with a caption bar below 240 rows (got $size)" \
  test "$width" = 320 -a "${height:-0}" -gt 240
check "render reports the ceiling hidden" grep -q "hidden" "$tmp/render.txt"
check "no temporary file left in the output" test -z "$(ls -A "$tmp/r" | grep tmp)"

"$bin" render "$map" -o "$tmp/c" --mode color --size 200x150 --view 30,40 --no-shading \
  --keep-ceiling --prefix room >/dev/null 2>&1
check "render --mode color exits 0" test $? -eq 0
check "only the color render written with the prefix" \
  test -s "$tmp/c/room_color.png" -a ! -e "$tmp/c/room_material.png"
"$bin" render "$map" -o "$tmp/e" --mode material --size 200x150 --eye 3,-4,6 --target 3,3,0 \
  --no-legend --hide furniture,chair --hide-above 2.0 >/dev/null 2>&1
check "render with --eye/--target exits 0" test $? -eq 0
check "look-at render written" test -s "$tmp/e/map_material.png"

expect_error "same point" "$bin" render "$map" -o "$tmp/x" --eye 1,1,1 --target 1,1,1
check "eye == target is a clear error" test $? -eq 0
expect_error "--size" "$bin" render "$map" -o "$tmp/x" --size 0x10
check "bad --size is a clear error" test $? -eq 0
expect_error "--mode" "$bin" render "$map" -o "$tmp/x" --mode depth
check "bad --mode is a clear error" test $? -eq 0
expect_error "--eye and --target" "$bin" render "$map" -o "$tmp/x" --eye 1,2,3
check "--eye without --target is a clear error" test $? -eq 0
expect_error "field of view" "$bin" render "$map" -o "$tmp/x" --fov 0
check "fov 0 is a clear error" test $? -eq 0
expect_error "unknown category" "$bin" render "$map" -o "$tmp/x" --hide sofa
check "unknown --hide category is a clear error" test $? -eq 0
expect_error "$tmp/missing.smap" "$bin" render "$tmp/missing.smap" -o "$tmp/x"
check "missing map names the file" test $? -eq 0

"$bin" render-frames synthetic:office:20 --frames 5,12 --ground-truth --size 160x120 \
  -o "$tmp/f" >/dev/null 2>&1
check "render-frames --ground-truth exits 0" test $? -eq 0
check "render-frames wrote frame_000005.png" test -s "$tmp/f/frame_000005.png"
check "render-frames wrote frame_000012.png" test -s "$tmp/f/frame_000012.png"
size=$(png_size "$tmp/f/frame_000005.png")
check "frame figure holds three 160-px panels (got $size)" test "${size%x*}" -ge 480
expect_error "not a frame position" "$bin" render-frames synthetic:office:20 --frames 25 \
  --ground-truth -o "$tmp/x"
check "frame out of range is a clear error" test $? -eq 0

summary
