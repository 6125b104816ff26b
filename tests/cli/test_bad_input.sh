#!/usr/bin/env bash
# Usage: test_bad_input.sh <sonomap binary> <shared folder>
# The real CLI on bad files (docs/reliability.md): each must exit 1 (not crash) and print
# `sonomap: error: <file>: <position>: <problem>`. Every check prints ok/FAIL. The inputs are made
# here (python3 writes the PNGs), so only the model rows need ../shared.
set -u
bin=$1
shared=$2
# shellcheck source=lib.sh source-path=SCRIPTDIR
. "$(dirname "$0")/lib.sh"  # tmp, ok, fail, summary
cd "$tmp" || exit 1
# expect_error <description> <exact stderr line> <command args...>: exit code 1 and that line.
# Replaces lib.sh's substring version: here the exact message is the contract, and a failure shows it.
expect_error() {
  local what=$1 line=$2
  shift 2
  local err rc
  err=$("$bin" "$@" 2>&1 >/dev/null)
  rc=$?
  if [ $rc -eq 1 ] && grep -qxF -- "$line" <<<"$err"; then
    ok "$what"
  else
    fail "$what (exit $rc)"
    echo "     expected: $line"
    echo "     got:      $(tail -n 3 <<<"$err")"
  fi
}

identity='1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n'
seven() {  # seven <folder> <depth value>: two 64x48 frames
  rm -rf "$1"
  mkdir -p "$1"
  printf '585 0 32\n0 585 24\n0 0 1\n' >"$1/camera-intrinsics.txt"
  for i in 0 1; do
    png "$1/frame-00000$i.depth.png" 64 48 16 1 "$2"
    png "$1/frame-00000$i.color.jpg" 64 48 8 3 120
    printf "$identity" >"$1/frame-00000$i.pose.txt"
  done
}
tum() {  # tum <folder>: two 640x480 frames, poses every 50 ms
  rm -rf "$1"
  mkdir -p "$1/rgb" "$1/depth"
  printf '1.00 rgb/1.png\n1.10 rgb/2.png\n' >"$1/rgb.txt"
  printf '1.01 depth/1.png\n1.11 depth/2.png\n' >"$1/depth.txt"
  printf '0.95 0 0 0 0 0 0 1\n1.00 0 0 0 0 0 0 1\n1.05 0 0 0 0 0 0 1\n1.10 0 0 0 0 0 0 1\n1.15 0 0 0 0 0 0 1\n' >"$1/groundtruth.txt"
  for n in 1 2; do
    png "$1/rgb/$n.png" 640 480 8 3 100
    png "$1/depth/$n.png" 640 480 16 1 5000
  done
}
map() { "$bin" map "$1" -o "$tmp/out" --no-labels "${@:2}"; }

# --- 7-Scenes folders --------------------------------------------------------------------------
seven s 1500
if map s >/dev/null 2>&1; then ok "good 7-Scenes folder maps"; else fail "good 7-Scenes folder maps"; fi
printf '1 0 0 1000000\n0 1 0 0\n0 0 1 0\n0 0 0 1\n' >s/frame-000001.pose.txt
expect_error "1000 km pose jump" "sonomap: error: frame 1: the sensor moved 1e+06 m since frame 0 (at most 50 m between frames): its pose is probably wrong (a unit, or a corrupt pose file)" map s -o out --no-labels
expect_error "1000 km pose jump, real-time" "sonomap: error: frame 1: the sensor moved 1e+06 m since frame 0 (at most 50 m between frames): its pose is probably wrong (a unit, or a corrupt pose file)" map s -o out --no-labels --realtime
printf '2 0 0 0\n0 2 0 0\n0 0 2 0\n0 0 0 1\n' >s/frame-000001.pose.txt
expect_error "scaled pose" "sonomap: error: s/frame-000001.pose.txt: pose is not a rigid transform (rotation is not orthonormal, |R^T R - I| = 3)" map s -o out --no-labels
printf '1 0.5 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n' >s/frame-000001.pose.txt
expect_error "sheared pose" "sonomap: error: s/frame-000001.pose.txt: pose is not a rigid transform (rotation is not orthonormal, |R^T R - I| = 0.5)" map s -o out --no-labels
printf '1 0 0 0\n0 1 0 0\n0 0 1 nan\n0 0 0 1\n' >s/frame-000001.pose.txt
expect_error "NaN in pose" "sonomap: error: s/frame-000001.pose.txt: line 3: 'nan' is not a finite number" map s -o out --no-labels
printf '1 0 0 0\n0 1 0 0\n0 0 1 inf\n0 0 0 1\n' >s/frame-000001.pose.txt
expect_error "inf in pose" "sonomap: error: s/frame-000001.pose.txt: line 3: 'inf' is not a finite number" map s -o out --no-labels
printf '1 0 0 0\n0 1 x 0\n' >s/frame-000001.pose.txt
expect_error "non-numeric pose" "sonomap: error: s/frame-000001.pose.txt: line 2: 'x' is not a finite number" map s -o out --no-labels
printf '1 0 0 0\n0 1 0 0\n' >s/frame-000001.pose.txt
expect_error "truncated pose" "sonomap: error: s/frame-000001.pose.txt: line 2: file ends after 2 of 4 matrix rows (truncated?)" map s -o out --no-labels
: >s/frame-000001.pose.txt
expect_error "empty pose" "sonomap: error: s/frame-000001.pose.txt: file is empty (expected a 4x4 matrix)" map s -o out --no-labels
rm s/frame-000001.pose.txt
expect_error "missing pose" "sonomap: error: s/frame-000001.pose.txt: file not found (frame 1 has a depth image but no pose.txt file)" map s -o out --no-labels

seven s 1500
printf '585 0 32\n0 585 24\n' >s/camera-intrinsics.txt
expect_error "truncated intrinsics" "sonomap: error: s/camera-intrinsics.txt: line 2: file ends after 2 of 3 matrix rows (truncated?)" map s -o out --no-labels
printf '585 0 32\n0 -585 24\n0 0 1\n' >s/camera-intrinsics.txt
expect_error "negative focal length" "sonomap: error: s/camera-intrinsics.txt: focal lengths must be finite and positive (fx=585, fy=-585, cx=32, cy=24)" map s -o out --no-labels
printf '585 0 32\n0 585 24\n0 1 1\n' >s/camera-intrinsics.txt
expect_error "not a pinhole matrix" "sonomap: error: s/camera-intrinsics.txt: not a pinhole camera matrix (expected 'fx 0 cx / 0 fy cy / 0 0 1')" map s -o out --no-labels

seven s 1500
png s/frame-000001.depth.png 64 48 8 1 100
expect_error "8-bit depth PNG" "sonomap: error: s/frame-000001.depth.png: depth PNG must be single-channel 16-bit, got 1 channel(s) of 8 bits" map s -o out --no-labels
png s/frame-000001.depth.png 32 24 16 1 1000
expect_error "depth size != color size" "sonomap: error: s/frame-000001.color.jpg: color image is 64x48 but the depth image frame-000001.depth.png is 32x24" map s -o out --no-labels
head -c 60 s/frame-000000.depth.png >s/frame-000001.depth.png
expect_error "truncated depth PNG" "sonomap: error: s/frame-000001.depth.png: cannot decode depth PNG (60 bytes; truncated or corrupt)" map s -o out --no-labels
printf 'GIF89a' >s/frame-000001.depth.png
expect_error "depth that is not a PNG" "sonomap: error: s/frame-000001.depth.png: not a PNG file (6 bytes; depth must be a 16-bit PNG)" map s -o out --no-labels
seven s 1500
printf '\xff\xd8\xff\xe0 cut' >s/frame-000001.color.jpg
expect_error "truncated JPEG" "sonomap: error: s/frame-000001.color.jpg: truncated JPEG (no end-of-image marker after 8 bytes)" map s -o out --no-labels
printf 'not an image' >s/frame-000001.color.jpg
expect_error "corrupt color image" "sonomap: error: s/frame-000001.color.jpg: cannot decode image (12 bytes; corrupt or not an image)" map s -o out --no-labels

# Frames without valid depth (all 0, or all 65535 = Kinect saturation) map nothing and say so.
for value in 0 65535; do
  seven z "$value"
  out=$(map z 2>&1)
  rc=$?
  if [ $rc -eq 0 ] && grep -q "^map: 0 occupied, 0 free voxels" <<<"$out" &&
    grep -q "^points 0 (invalid depth 6144," <<<"$out"; then
    ok "depth all $value: exits 0, empty map reported"
  else
    fail "depth all $value: exits 0, empty map reported (exit $rc)"
    tail -n 4 <<<"$out"
  fi
done

# --- TUM folders ---------------------------------------------------------------------------------
tum t
if map t >/dev/null 2>&1; then ok "good TUM folder maps"; else fail "good TUM folder maps"; fi
printf '1.01 depth/1.png\n1.01 depth/2.png\n' >t/depth.txt
expect_error "duplicate timestamps" "sonomap: error: t/depth.txt: line 2: timestamp 1.010000 repeats line 1" map t -o out --no-labels
printf '1.11 depth/1.png\n1.01 depth/2.png\n' >t/depth.txt
expect_error "unsorted timestamps" "sonomap: error: t/depth.txt: line 2: timestamp 1.010000 is earlier than 1.110000 on line 1 (timestamps must increase)" map t -o out --no-labels
printf '1.01\n' >t/depth.txt
expect_error "list line with one column" "sonomap: error: t/depth.txt: line 1: expected 'timestamp filename', found 1 fields" map t -o out --no-labels
tum t
printf '0.95 0 0 0 0 0 1\n' >t/groundtruth.txt
expect_error "ground truth with 7 columns" "sonomap: error: t/groundtruth.txt: line 1: expected 'timestamp tx ty tz qx qy qz qw', found 7 fields" map t -o out --no-labels
printf '0.95 0 0 0 0 0 0 nan\n' >t/groundtruth.txt
expect_error "NaN quaternion" "sonomap: error: t/groundtruth.txt: line 1: 'nan' is not a finite number" map t -o out --no-labels
printf '0.95 0 0 0 0 0 0 0\n' >t/groundtruth.txt
expect_error "zero quaternion" "sonomap: error: t/groundtruth.txt: line 1: quaternion norm is 0, expected 1" map t -o out --no-labels
printf '# empty\n' >t/groundtruth.txt
expect_error "no poses" "sonomap: error: t/groundtruth.txt: no poses (a TUM folder needs ground-truth poses to map)" map t -o out --no-labels
tum t
png t/rgb/2.png 320 240 8 3 100
expect_error "rgb size != depth size" "sonomap: error: t/rgb/2.png: color image is 320x240 but the depth image t/depth/2.png is 640x480" map t -o out --no-labels

# --- map files -----------------------------------------------------------------------------------
seven s 1500
map s >/dev/null 2>&1
cp "$tmp/out/map.smap" good.smap
size=$(stat -c %s good.smap)
expect_error "missing map file" "sonomap: error: nope.smap: cannot open map file" info nope.smap
expect_error "folder as map file" "sonomap: error: s: is a folder, not a map file" info s
: >empty.smap
expect_error "empty map file" "sonomap: error: empty.smap: file is empty (0 bytes; not a map file)" info empty.smap
printf 'ply\nformat ascii 1.0\n' >foreign.smap
expect_error "wrong magic" "sonomap: error: foreign.smap: not a sonomap map file (bad magic at byte 0)" info foreign.smap
cp good.smap version.smap
printf '\x04' | dd of=version.smap bs=1 seek=8 conv=notrunc 2>/dev/null
expect_error "wrong version" "sonomap: error: version.smap: unsupported map file version 4 (this build reads versions 1 to 3)" info version.smap
cp good.smap header.smap
printf '\x55' | dd of=header.smap bs=1 seek=20 conv=notrunc 2>/dev/null
expect_error "header checksum" "sonomap: error: header.smap: header checksum mismatch (byte 72): the file is corrupt" info header.smap
cp good.smap payload.smap
printf '\x55' | dd of=payload.smap bs=1 seek=$((size - 14)) conv=notrunc 2>/dev/null
expect_error "payload checksum" "sonomap: error: payload.smap: payload checksum mismatch (byte $((size - 12))): the file is corrupt" info payload.smap
expect_error "payload checksum (acoustics)" "sonomap: error: payload.smap: payload checksum mismatch (byte $((size - 12))): the file is corrupt" acoustics payload.smap
head -c 100 good.smap >cut.smap
blocks=$(od -An -t u8 -j 64 -N 8 good.smap | tr -d ' ')
expect_error "truncated payload" "sonomap: error: cut.smap: truncated or corrupt: the header announces $blocks blocks, more than the file's 100 bytes can hold" info cut.smap
head -c $((size - 4)) good.smap >cut_end.smap
expect_error "truncated end marker" "sonomap: error: cut_end.smap: truncated at byte $((size - 4)) (reading end marker; file has $((size - 4)) bytes)" info cut_end.smap
# Devices, FIFOs and huge files are refused before anything is read (under `timeout`: the old
# reader read /dev/zero forever and blocked in the FIFO's open).
timed_error() {  # timed_error <description> <exact stderr line> <command args...>, at most 20 s
  local real=$bin
  bin=timeout
  expect_error "$1" "$2" 20 "$real" "${@:3}"
  bin=$real
}
timed_error "/dev/zero as map file" "sonomap: error: /dev/zero: not a regular file (a character device), not a map file" info /dev/zero
mkfifo fifo.smap
timed_error "FIFO as map file" "sonomap: error: fifo.smap: not a regular file (a FIFO), not a map file" info fifo.smap
timed_error "FIFO as map file (acoustics)" "sonomap: error: fifo.smap: not a regular file (a FIFO), not a map file" acoustics fifo.smap
truncate -s 5G huge.smap  # sparse: takes no disk space
timed_error "5 GiB file of zeros as map file" "sonomap: error: huge.smap: not a sonomap map file (bad magic at byte 0)" info huge.smap
timed_error "/dev/zero as material database" "sonomap: error: /dev/zero: not a regular file (a character device)" acoustics good.smap --materials /dev/zero
timed_error "FIFO as material assignment" "sonomap: error: fifo.smap: not a regular file (a FIFO)" acoustics good.smap --assignment fifo.smap
expect_error "folder as material database" "sonomap: error: s: is a directory" acoustics good.smap --materials s

# An output that names an input is refused before any work, and the input is left as it was.
keep_intact() {  # keep_intact <description> <file> <exact stderr line> <command args...>
  local what=$1 file=$2
  shift 2
  cp "$file" before.bak
  expect_error "$what" "$@"
  if cmp -s "$file" before.bak; then ok "$what: input unchanged"; else fail "$what: input unchanged"; fi
}
mkdir -p out2
cp good.smap out2/map.smap
keep_intact "--report over the map" out2/map.smap "sonomap: error: --report out2/map.smap is the same file as the input <map> out2/map.smap: refusing to overwrite an input" acoustics --unknown-material concrete out2/map.smap --report out2/map.smap
keep_intact "--report over the map (./ spelling)" out2/map.smap "sonomap: error: --report ./out2/../out2/map.smap is the same file as the input <map> out2/map.smap: refusing to overwrite an input" acoustics --unknown-material concrete out2/map.smap --report ./out2/../out2/map.smap
ln -sf map.smap out2/link.json
keep_intact "--report over the map (symlink)" out2/map.smap "sonomap: error: --report out2/link.json is the same file as the input <map> out2/map.smap: refusing to overwrite an input" acoustics --unknown-material concrete out2/map.smap --report out2/link.json
ln -f out2/map.smap out2/hard.smap
keep_intact "--report over the map (hard link)" out2/map.smap "sonomap: error: --report out2/map.smap is the same file as the input <map> out2/hard.smap: refusing to overwrite an input" acoustics --unknown-material concrete out2/hard.smap --report out2/map.smap
expect_error "--report and --mesh the same file" "sonomap: error: --mesh r.json is the same file as --report r.json: refusing to write one over the other" acoustics good.smap --report r.json --mesh r.json
cp good.smap m_color.png
keep_intact "render image over the map" m_color.png "sonomap: error: the color image of -o ./m_color.png is the same file as the input <map> m_color.png: refusing to overwrite an input" render m_color.png -o . --prefix m

# Outputs that are not regular files keep what they are: a device is written through, a FIFO feeds
# its reader, a symbolic link stays a link and its target gets the content.
if mknod nul c 1 3 2>/dev/null; then
  if "$bin" acoustics good.smap --unknown-material concrete --report nul >/dev/null 2>&1 && [ -c nul ]; then
    ok "--report to a null device keeps the device"
  else
    fail "--report to a null device keeps the device"
  fi
else
  echo "skip null device check: mknod needs root"
fi
# A full disk (/dev/full: every write fails with ENOSPC) is said so, with the system's reason.
if [ -c /dev/full ]; then
  expect_error "--report on a full disk" "sonomap: error: /dev/full: write failed: No space left on device" acoustics good.smap --unknown-material concrete --report /dev/full
fi
mkfifo report.fifo
timeout 20 cat report.fifo >from_fifo.json &
reader=$!
timeout 20 "$bin" acoustics good.smap --unknown-material concrete --report report.fifo >/dev/null 2>&1
wait $reader
if [ -p report.fifo ] && grep -q '"rt60' from_fifo.json; then ok "--report to a FIFO feeds its reader"; else fail "--report to a FIFO feeds its reader"; fi
printf 'old' >real.json
ln -sf real.json report_link.json
"$bin" acoustics good.smap --unknown-material concrete --report report_link.json >/dev/null 2>&1
if [ -L report_link.json ] && grep -q '"rt60' real.json; then ok "--report to a symlink keeps the link"; else fail "--report to a symlink keeps the link"; fi
expect_error "--report to a folder" "sonomap: error: s: is a directory, cannot write a file in its place" acoustics good.smap --unknown-material concrete --report s

# --- meshes (voxelize) ---------------------------------------------------------------------------
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl concrete\nf 1 2 4\n' >range.obj
expect_error "OBJ index out of range" "sonomap: error: range.obj: line 5: vertex index 4 is out of range (only 3 vertices so far)" voxelize range.obj -o v.smap
printf 'v 0 0 nan\n' >nan.obj
expect_error "OBJ NaN vertex" "sonomap: error: nan.obj: line 1: 'nan' is not a finite number" voxelize nan.obj -o v.smap
expect_error "missing mesh" "sonomap: error: nope.obj: file not found" voxelize nope.obj -o v.smap
: >empty.ply
expect_error "empty PLY" "sonomap: error: empty.ply: file is empty" voxelize empty.ply -o v.smap
printf 'plyx\n' >magic.ply
expect_error "PLY bad magic" "sonomap: error: magic.ply: line 1: not a PLY file (no 'ply' magic)" voxelize magic.ply -o v.smap
printf 'ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n' >count.ply
expect_error "PLY count beyond the file" "sonomap: error: count.ply: line 9: the file is truncated (expected more element data)" voxelize count.ply -o v.smap
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n' >noend.ply
expect_error "PLY without end_header" "sonomap: error: noend.ply: the header has no end_header line" voxelize noend.ply -o v.smap
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nusemtl concrete\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n' >tet.obj
keep_intact "voxelize -o over the mesh" tet.obj "sonomap: error: -o tet.obj is the same file as the input <mesh> tet.obj: refusing to overwrite an input" voxelize tet.obj -o tet.obj
printf '{}' >db.json  # checked before it is read
keep_intact "voxelize -o over the material database" db.json "sonomap: error: -o ./db.json is the same file as the input --materials db.json: refusing to overwrite an input" voxelize tet.obj --materials db.json -o ./db.json
# The seminar room of issue 14 (6.19 x 8.59 x 2.99 m, a closed radiator inside) as OBJ boxes.
room_obj() {  # room_obj <out> <mesh units per m> <ceiling material or "none"> <-x wall material>
  python3 - "$@" <<'PY'
import sys
out, k, ceiling, wall = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4]
def box(lo, hi, mats, base):
    s = "".join("v %g %g %g\n" % tuple((hi if i >> a & 1 else lo)[a] * k for a in range(3)) for i in range(8))
    for q, m in zip([(0, 2, 6, 4), (1, 5, 7, 3), (0, 4, 5, 1), (2, 3, 7, 6), (0, 1, 3, 2), (4, 6, 7, 5)], mats):
        if m != "none":
            s += "usemtl %s\nf %d %d %d %d\n" % ((m,) + tuple(base + i for i in q))
    return s
room = box((0, 0, 0), (6.19, 8.59, 2.99), [wall, "concrete", "concrete", "concrete", "linoleum", ceiling], 1)
open(out, "w").write(room + box((1.0, 0.05, 0.2), (2.5, 0.15, 0.8), ["wood"] * 6, 9))
PY
}
room_obj open.obj 1 none concrete
expect_error "open mesh: a radiator is not the room" "sonomap: error: open.obj: the mesh is not closed at 0.05 m resolution: its largest enclosed space (0.04 m3) fills only 0.025 % of its bounding box (6.20 x 8.60 x 3.00 m; a room fills at least 25 %), so it is the inside of an object (a radiator, a cabinet), not the room; close the mesh (add the missing ceiling, wall or floor faces), or pass --seed X Y Z inside the room if the room is that small part" voxelize open.obj -o v.smap
room_obj mm.obj 1000 plywood concrete
expect_error "mesh in millimetres" "sonomap: error: mm.obj: bounds 6190 x 8590 x 2990 m need 1.27e+15 voxels (7.88e+10 on the surface) at 0.05 m, more than the 6e+08 (5e+07 on the surface) a map can hold: is the mesh in millimetres? use --scale 0.001" voxelize mm.obj -o v.smap
if "$bin" voxelize mm.obj --scale 0.001 -o mm.smap >/dev/null 2>&1 &&
  "$bin" acoustics mm.smap --json | python3 -c 'import json, sys; v = json.load(sys.stdin)["volume_m3"]; sys.exit(not 150 < v < 165)'; then
  ok "voxelize --scale 0.001 reads the millimetre mesh in metres"
else
  fail "voxelize --scale 0.001 reads the millimetre mesh in metres"
fi
# Your own database with a partial assignment: voxelize and acoustics check the same way.
row='"absorption": [null, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, null]'
printf '{"materials": [{"name": "concrete", %s}, {"name": "linoleum", %s}, {"name": "plywood", %s}, {"name": "wood", %s}]}' "$row" "$row" "$row" "$row" >mine.json
printf '{"categories": {"wall": "concrete", "floor": "linoleum", "ceiling": "plywood"}}' >partial.json
room_obj window.obj 1 plywood window
expect_error "partial assignment (voxelize)" "sonomap: error: partial.json: category 'window' is not listed, so it keeps the paper's material 'thick glass', which is not in mine.json (window.obj has window surfaces); list \"window\" with a material of mine.json in partial.json" voxelize window.obj --materials mine.json --assignment partial.json -o v.smap
"$bin" voxelize window.obj -o window.smap >/dev/null 2>&1
expect_error "partial assignment (acoustics)" "sonomap: error: partial.json: category 'window' is not listed, so it keeps the paper's material 'thick glass', which is not in mine.json (window.smap has window surfaces); list \"window\" with a material of mine.json in partial.json" acoustics window.smap --materials mine.json --assignment partial.json
room_obj closed.obj 1 plywood concrete
if "$bin" voxelize closed.obj --materials mine.json --assignment partial.json -o closed.smap >/dev/null 2>&1 &&
  "$bin" acoustics closed.smap --materials mine.json --assignment partial.json >/dev/null 2>&1; then
  ok "partial assignment covering the map's categories (voxelize and acoustics)"
else
  fail "partial assignment covering the map's categories (voxelize and acoustics)"
fi

# --- images and models (segment) -----------------------------------------------------------------
expect_error "missing image" "sonomap: error: nope.png: image file not found" segment nope.png -o l.png
printf 'garbage' >g.png
expect_error "corrupt image" "sonomap: error: g.png: not an image OpenCV can decode" segment g.png -o l.png
png ok.png 16 12 8 3 100  # a valid image, so the model is what fails
expect_error "missing model file" "sonomap: error: /nonexistent/x.onnx: model file not found" segment ok.png -o l.png --model /nonexistent/x.onnx
err=$(SONOMAP_MODELS=/nonexistent/models "$bin" segment ok.png -o l.png --model nosuch 2>&1 >/dev/null)
if [ $? -eq 1 ] && grep -qF '$SONOMAP_MODELS names /nonexistent/models, which is not a directory' <<<"$err"; then
  ok "a SONOMAP_MODELS folder that does not exist is named"
else
  fail "a SONOMAP_MODELS folder that does not exist is named (got: $err)"
fi
expect_error "folder as image" "sonomap: error: s: is a directory" segment s -o l.png
timed_error "FIFO as image" "sonomap: error: fifo.smap: not a regular file (a FIFO)" segment fifo.smap -o l.png
keep_intact "segment -o over the image" ok.png "sonomap: error: -o ok.png is the same file as the input <image> ok.png: refusing to overwrite an input" segment ok.png -o ok.png
cp ok.png ok_overlay.png
keep_intact "segment overlay over the image" ok_overlay.png "sonomap: error: the overlay of -o ok_overlay.png is the same file as the input <image> ok_overlay.png: refusing to overwrite an input" segment ok_overlay.png -o ok.png
head -c $((16 * 12 * 2 * 4)) /dev/zero >u.bin
keep_intact "crf -o over the image" ok.png "sonomap: error: -o ok.png is the same file as the input --image ok.png: refusing to overwrite an input" crf --image ok.png --unary u.bin --labels 2 -o ok.png
keep_intact "crf -o over the unary" u.bin "sonomap: error: -o u.bin is the same file as the input --unary u.bin: refusing to overwrite an input" crf --image ok.png --unary u.bin --labels 2 -o u.bin
if "$bin" crf --image ok.png --unary u.bin --labels 2 -o crf.png >/dev/null 2>&1 && is_png crf.png; then ok "crf to another file still works"; else fail "crf to another file still works"; fi
expect_error "crf --iterations 1e8" "--iterations: Value 100000000 not in range 0 to 100" crf --image ok.png --unary u.bin --labels 2 -o crf3.png --iterations 100000000
expect_error "render-frames --crf-iterations 1e8" "--crf-iterations: Value 100000000 not in range 0 to 100" render-frames synthetic:office:2 -o rf --crf-iterations 100000000
mkdir -p md
printf '{"sonomap_model_manifest": 1, "name": "noinput", "file": "x.onnx", "output": {"kind": "labels", "num_classes": 32, "label_set": "ade20k"}}' >md/noinput.json
expect_error "manifest without input" "sonomap: error: md/noinput.json: missing object \"input\"" segment ok.png -o l.png --model md/noinput.json
real="$shared/models/mosaic_r3_labels.onnx"
if [ -f "$real" ]; then
  png img.png 64 48 8 3 100
  head -c 5000 "$real" >md/cut.onnx
  manifest() {  # manifest <name> <file> <width> <classes>
    printf '{"sonomap_model_manifest": 1, "name": "%s", "file": "%s", "input": {"name": "input_nhwc", "layout": "nhwc", "width": %d, "height": %d, "range": [0, 255]}, "output": {"kind": "labels", "num_classes": %d, "label_set": "ade20k"}}' \
      "$1" "$2" "$3" "$3" "$4" >"md/$1.json"
  }
  manifest cut cut.onnx 512 32
  manifest small "$real" 256 32
  manifest classes "$real" 512 7
  expect_error "corrupt ONNX" "sonomap: error: $tmp/md/cut.onnx: not a model OpenCV DNN can read (corrupt or unsupported ONNX): OpenCV(4.6.0) ./modules/dnn/src/onnx/onnx_importer.cpp:260: error: (-210:Unsupported format or combination of formats) Failed to parse ONNX model: $tmp/md/cut.onnx in function 'ONNXImporter'" segment img.png -o l.png --models-dir md --model cut
  err=$("$bin" segment img.png -o l.png --models-dir md --model small 2>&1 >/dev/null)
  if [ $? -eq 1 ] && grep -qF "sonomap: error: $real (manifest $tmp/md/small.json): inference failed for input \"input_nhwc\" [1,256,256,3] (NHWC); check the manifest's input name, size and layout against the model" <<<"$err"; then
    ok "ONNX input size mismatch"
  else
    fail "ONNX input size mismatch"
    echo "$err" | tail -n 2
  fi
  expect_error "wrong class count" "sonomap: error: $real (manifest $tmp/md/classes.json): output label 12 at pixel 1149 is not a class index in 0..6" segment img.png -o l.png --models-dir md --model classes
elif [ "${CI:-}" = "true" ]; then
  fail "../shared/models present in CI"
else
  echo "skip model checks: $real not found"
fi

# --- option values and combinations (issue 17) --------------------------------------------------
# CLI11's own parse errors keep its message but exit 1 (they used to exit 105, 106, ...).
"$bin" map --no-such-flag >/dev/null 2>&1
rc=$?
if [ $rc -eq 1 ]; then ok "map --no-such-flag exits 1"; else fail "map --no-such-flag exits 1 (exit $rc)"; fi
err=$("$bin" map s -o out --no-such-flag 2>&1 >/dev/null)
rc=$?
if [ $rc -eq 1 ] && grep -qxF -- "The following argument was not expected: --no-such-flag" <<<"$err"; then
  ok "unknown option exits 1 with CLI11's message"
else
  fail "unknown option exits 1 with CLI11's message (exit $rc)"
fi
"$bin" demo --frames many >/dev/null 2>&1
rc=$?
if [ $rc -eq 1 ]; then ok "option value of the wrong type exits 1"; else fail "option value of the wrong type exits 1 (exit $rc)"; fi
"$bin" render good.smap >/dev/null 2>&1
rc=$?
if [ $rc -eq 1 ]; then ok "missing required option exits 1"; else fail "missing required option exits 1 (exit $rc)"; fi
if "$bin" --help >/dev/null 2>&1 && "$bin" map --help >/dev/null 2>&1 && "$bin" --version >/dev/null 2>&1; then
  ok "--help and --version exit 0"
else
  fail "--help and --version exit 0"
fi
seven s 1500
expect_error "--max-range nan" "sonomap: error: map.max_range_m (--max-range) = nan: must be finite (<= 0: off)" map s -o out --no-labels --max-range nan
expect_error "--max-memory inf" "sonomap: error: map.max_memory_mib (--max-memory) = inf: must be finite and >= 0 (0: no limit)" map s -o out --no-labels --max-memory inf
expect_error "bench mapping --rays-per-voxel -5" "sonomap: error: --rays-per-voxel -5: expected 0 (exact), 1 (voxel) or 8 (octant)" bench mapping s --rays-per-voxel -5
expect_error "bench mapping --max-range nan" "sonomap: error: --max-range nan: must be finite (<= 0: off), as map.max_range_m" bench mapping s --max-range nan
expect_error "--rays with --exact-rays" "--rays excludes --exact-rays" map s -o out --no-labels --rays voxel --exact-rays
expect_error "--resume with --fresh" "sonomap: error: --resume and --fresh exclude each other (--resume continues the interrupted run, --fresh starts over)" map s -o out --no-labels --resume --fresh
expect_error "render --hide-above nan" "sonomap: error: --hide-above nan: must be a finite height (m)" render good.smap -o rr --hide-above nan
expect_error "render --prefix ../.." "sonomap: error: --prefix '../..': must be a plain file-name prefix (no '/' or '..')" render good.smap -o rr --prefix ../..
expect_error "render --prefix with a folder" "sonomap: error: --prefix 'sub/map': must be a plain file-name prefix (no '/' or '..')" render good.smap -o rr --prefix sub/map
expect_error "render-frames --max-depth -1" "sonomap: error: --max-depth -1: must be a finite depth > 0 (m)" render-frames s -o rf --ground-truth --max-depth -1
expect_error "render-frames --max-depth nan" "sonomap: error: --max-depth nan: must be a finite depth > 0 (m)" render-frames s -o rf --ground-truth --max-depth nan
expect_error "demo --threads 0" "sonomap: error: --threads 0 must be in [1, 256]" demo -o demo-out --threads 0
expect_error "segment -o x.jpg" "sonomap: error: -o x.jpg: the label image is written as PNG; use a .png file name, not '.jpg'" segment ok.png -o x.jpg
expect_error "segment --label-confidence nan" "sonomap: error: --label-confidence nan: must be in [0, 1]" segment ok.png -o l.png --label-confidence nan

# --- decompression bombs and implausible intrinsics (issue 17) ------------------------------------
# claim <path> <width> <height> <bits> <color type 0|2>: a PNG of ~70 bytes whose IHDR announces the
# size, with a one-byte IDAT. Run under a 2 GB address-space limit: a reader that decodes first
# would allocate 0.8-1.2 GB (20 GB through `segment` before) and fail or be killed.
claim() {
  python3 - "$@" <<'PY'
import struct, sys, zlib
path, w, h, bits, color = sys.argv[1], *map(int, sys.argv[2:])
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
ihdr = struct.pack(">IIBBBBB", w, h, bits, color, 0, 0, 0)
open(path, "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0")) + chunk(b"IEND", b""))
PY
}
# ASan reserves terabytes of shadow address space, which a virtual-memory limit forbids: under the
# sanitizers the checks run without it (ASan's own allocator limits catch a regression there).
if ldd "$bin" 2>/dev/null | grep -q libasan; then
  printf '#!/bin/sh\nexec "$@"\n' >limited
else
  printf '#!/bin/sh\nulimit -v 2000000\nexec "$@"\n' >limited
fi
chmod +x limited
limited_error() {  # limited_error <description> <exact stderr line> <command args...>, under 2 GB
  local real=$bin
  bin=$tmp/limited
  expect_error "$1" "$2" "$real" "${@:3}"
  bin=$real
}
claim bomb.png 20000 20000 8 2
limited_error "20000x20000 PNG (segment)" "sonomap: error: bomb.png: image is 20000x20000 (400.0 megapixels), above the limit of 64 megapixels" segment bomb.png -o l.png
limited_error "20000x20000 PNG (crf --image)" "sonomap: error: bomb.png: image is 20000x20000 (400.0 megapixels), above the limit of 64 megapixels" crf --image bomb.png --unary u.bin --labels 2 -o crf2.png
seven s 1500
claim s/frame-000000.depth.png 20000 20000 16 0
limited_error "20000x20000 depth PNG" "sonomap: error: s/frame-000000.depth.png: image is 20000x20000 (400.0 megapixels), above the limit of 64 megapixels" map s -o out --no-labels
seven s 1500
claim s/frame-000000.color.jpg 20000 20000 8 2
limited_error "20000x20000 color image" "sonomap: error: s/frame-000000.color.jpg: image is 20000x20000 (400.0 megapixels), above the limit of 64 megapixels" map s -o out --no-labels
claim s/frame-000000.color.jpg 9000 10 8 2
expect_error "color image 9000 px wide" "sonomap: error: s/frame-000000.color.jpg: image is 9000x10, above the limit of 8192 pixels on a side for depth and color frames" map s -o out --no-labels
seven s 1500
printf '0.5 0 32\n0 0.5 24\n0 0 1\n' >s/camera-intrinsics.txt
expect_error "focal length below 1 px" "sonomap: error: s/camera-intrinsics.txt: focal lengths must be in [1, 100000] px (fx=0.5, fy=0.5, cx=32, cy=24)" map s -o out --no-labels
printf '585 0 62\n0 585 46\n0 0 1\n' >s/camera-intrinsics.txt  # the K of 128x96 images
expect_error "K of another image size" "sonomap: error: s/camera-intrinsics.txt: principal point (62, 46) is far from the centre of the 64x48 image s/frame-000000.depth.png (K: fx=585, fy=585, cx=62, cy=46; expected |cx - 32| <= 16 and |cy - 24| <= 12): the K probably belongs to another image size; camera-intrinsics.txt must hold the K for 64x48 images" map s -o out --no-labels

summary "bad input"
