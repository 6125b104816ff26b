#!/usr/bin/env bash
# sonomap simulate end to end on a closed box mesh (voxelized on the fly) and on a demo scan:
# the report's last line, the early reflections against the box's analytic images, the WAV and
# JSON files, determinism, and bad input (docs/simulation.md).
set -u
sonomap=$1
. "$(dirname "$0")/lib.sh"

# A 4 x 5 x 3 m box whose faces carry materials (outward normals do not matter to voxelize).
cat >"$tmp/box.obj" <<'OBJ'
v 0 0 0
v 4 0 0
v 4 5 0
v 0 5 0
v 0 0 3
v 4 0 3
v 4 5 3
v 0 5 3
usemtl linoleum
f 1 2 3
f 1 3 4
usemtl plywood
f 5 6 7
f 5 7 8
usemtl wood
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
OBJ

run=("$sonomap" simulate "$tmp/box.obj" --source 1.2,1.5,1.4 --receiver 2.7,3.6,1.1 --rays 20000
  --duration 1.5 --seed 7 --threads 2)
"${run[@]}" --json -o "$tmp/out" >"$tmp/a.json" 2>"$tmp/a.err"
check "simulate on a mesh exits 0" [ $? -eq 0 ]
check "writes simulation.json and the impulse response" [ -s "$tmp/out/simulation.json" ] && [ -s "$tmp/out/rir_s0_r0.wav" ]
check "the last line is one JSON object with the parameters and the early reflections" python3 - "$tmp/a.json" <<'PY'
import json, math, sys
j = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
p = j["pairs"][0]
t30 = p["parameters"]["t30_s"]
eyring = j["reference"]["rt60_eyring_s"]
assert len(t30) == 6 and all(t is not None and t > 0 for t in t30), t30
# The box is closed and its walls 5 cm voxels: the image sources lie where the box's do.
src, rcv = (1.2, 1.5, 1.4), (2.7, 3.6, 1.1)
first = p["early_reflections"][0]
assert first["order"] == 0 and abs(first["distance_m"] - math.dist(src, rcv)) < 1e-9, first
orders = [e["order"] for e in p["early_reflections"]]
assert orders.count(1) == 6 and orders.count(2) == 18 and orders.count(3) == 38, orders
floor = [e for e in p["early_reflections"] if e["order"] == 1 and e["materials"] == ["linoleum"]]
# The floor voxels lie on z = 0 (the face) to 0.05 and keep the face's position: the image source
# is where the box's is.
assert len(floor) == 1 and abs(floor[0]["image_source"][2] - (-1.4)) <= 1e-6, floor
ceiling = [e for e in p["early_reflections"] if e["order"] == 1 and e["materials"] == ["plywood"]]
assert len(ceiling) == 1 and abs(ceiling[0]["image_source"][2] - 4.6) <= 1e-6, ceiling
img = floor[0]["image_source"]
d = math.dist(rcv, img)
assert all(abs(a - (i - r) / d) < 1e-9 for a, i, r in zip(floor[0]["arrival_direction"], img, rcv))
assert j["scene"]["closure"] == "closed", j["scene"]
for t, e in zip(t30, eyring):
    assert 0.7 < t / e < 1.5, (t30, eyring)  # specular box, scattering 0.1: Eyring is a guide
PY
check "the WAV is mono 48 kHz 32-bit float, 1.5 s long" python3 - "$tmp/out/rir_s0_r0.wav" <<'PY'
import struct, sys
b = open(sys.argv[1], "rb").read()
assert b[:4] == b"RIFF" and b[8:12] == b"WAVE"
i = 12
while b[i:i + 4] != b"fmt ":
    i += 8 + struct.unpack("<I", b[i + 4:i + 8])[0]
fmt, channels, rate = struct.unpack("<HHI", b[i + 8:i + 16])
bits = struct.unpack("<H", b[i + 22:i + 24])[0]
assert (fmt in (3, 0xFFFE)) and channels == 1 and rate == 48000 and bits == 32, (fmt, channels, rate, bits)
i = b.index(b"data")
n = struct.unpack("<I", b[i + 4:i + 8])[0] // 4
assert n == 72000, n
PY
"${run[@]}" --json >"$tmp/b.json" 2>/dev/null
check "the same seed gives the same result" python3 - "$tmp/a.json" "$tmp/b.json" <<'PY'
import json, sys
a, b = (json.loads(open(f).read().strip().splitlines()[-1]) for f in sys.argv[1:])
assert a["pairs"] == b["pairs"] or a["pairs"][0]["parameters"] == b["pairs"][0]["parameters"]
PY
"$sonomap" simulate "$tmp/box.obj" --source 1.2,1.5,1.4 --source 3,4,2 --receiver 2.7,3.6,1.1 \
  --receiver 0.5,0.5,0.5 --rays 2000 --duration 0.5 --json >"$tmp/c.json" 2>/dev/null
check "several sources and receivers: every pair" python3 -c "
import json; j = json.loads(open('$tmp/c.json').read().strip().splitlines()[-1])
assert [(p['source'], p['receiver']) for p in j['pairs']] == [(0, 0), (0, 1), (1, 0), (1, 1)]"

# trace: a ray from a microphone along +x reflects on the x walls, where the mesh's faces are (the
# voxels keep the mesh's position within them: x = 4 and x = 0, not their layers' centres).
"$sonomap" trace "$tmp/box.obj" --from 1.2,1.5,1.4 --direction 0,0 --bounces 2 --no-air --json \
  >"$tmp/t.json" 2>/dev/null
check "trace follows the ray wall to wall with the energy left" python3 - "$tmp/t.json" <<'PY'
import json, sys
j = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
s = j["segments"]
assert len(s) == 3 and all(x["reflects"] for x in s), s
ends = [x["end"][0] for x in s]
assert abs(ends[0] - 4.0) < 1e-9 and abs(ends[1] - 0.0) < 1e-9 and abs(ends[2] - 4.0) < 1e-9, ends
assert all(abs(x["end"][1] - 1.5) < 1e-9 and abs(x["end"][2] - 1.4) < 1e-9 for x in s)
assert s[0]["material"] == "wood" and abs(s[1]["distance_m"] - (2.8 + 4.0)) < 1e-9
assert s[2]["energy"][3] < s[1]["energy"][3] < s[0]["energy"][3] < 1
PY
check "trace: a malformed direction" expect_error "--direction '30': expected az,el in degrees" \
  "$sonomap" trace "$tmp/box.obj" --from 1,1,1 --direction 30
check "trace: elevation out of range" expect_error "elevation 95 must be in [-90, 90] degrees" \
  "$sonomap" trace "$tmp/box.obj" --from 1,1,1 --direction 0,95
check "trace: a start in a wall" expect_error "is inside an occupied voxel" \
  "$sonomap" trace "$tmp/box.obj" --from 1,1,3.02 --direction 0,0

# A demo scan: open, closed by its envelope for the simulation.
"$sonomap" demo -o "$tmp/demo" --frames 40 --no-renders >/dev/null 2>&1
"$sonomap" simulate "$tmp/demo/map.smap" --source 1.5,3,1.2 --receiver 4.5,4,1.2 --rays 5000 \
  --duration 1 --json >"$tmp/d.json" 2>/dev/null
check "a scan is closed by its envelope and loses no energy" python3 -c "
import json; j = json.loads(open('$tmp/d.json').read().strip().splitlines()[-1])
assert j['scene']['closure'] == 'envelope' and j['scene']['inferred_cells'] > 0, j['scene']
assert max(j['ray_tracing'][0]['escaped_energy']) < 0.01, j['ray_tracing']"
"$sonomap" simulate "$tmp/demo/map.smap" --source 1.5,3,1.2 --receiver 4.5,4,1.2 --rays 2000 \
  --duration 1 --no-envelope --json >"$tmp/e.json" 2>/dev/null
check "--no-envelope: sound leaves through the scan's holes" python3 -c "
import json; j = json.loads(open('$tmp/e.json').read().strip().splitlines()[-1])
assert j['scene']['closure'].startswith('open') and max(j['ray_tracing'][0]['escaped_energy']) > 0.05, j"

# Bad input.
check "a source outside the map" expect_error "source 0 (40, 1, 1) is outside the map" \
  "$sonomap" simulate "$tmp/box.obj" --source 40,1,1 --receiver 1,1,1 --rays 10
check "a receiver in a wall" expect_error "receiver 0 (1, 1, 3.02) is inside an occupied voxel" \
  "$sonomap" simulate "$tmp/box.obj" --source 1,1,1 --receiver 1,1,3.02 --rays 10
check "a malformed position" expect_error "--source '1,2': expected x,y,z in metres" \
  "$sonomap" simulate "$tmp/box.obj" --source 1,2 --receiver 1,1,1
check "a non-finite position" expect_error "--receiver 'nan,1,1': expected x,y,z" \
  "$sonomap" simulate "$tmp/box.obj" --source 1,1,1 --receiver nan,1,1
check "no rays" expect_error "--rays must be positive" \
  "$sonomap" simulate "$tmp/box.obj" --source 1,1,1 --receiver 2,2,2 --rays 0
check "a bad order" expect_error "image-source order 12 must be in [0, 8]" \
  "$sonomap" simulate "$tmp/box.obj" --source 1,1,1 --receiver 2,2,2 --order 12
check "a missing input" expect_error "$tmp/none.smap" \
  "$sonomap" simulate "$tmp/none.smap" --source 1,1,1 --receiver 2,2,2
printf 'SMAP garbage' >"$tmp/bad.smap"
check "a corrupt map" expect_error "$tmp/bad.smap" \
  "$sonomap" simulate "$tmp/bad.smap" --source 1,1,1 --receiver 2,2,2
check "an output folder that is a file" expect_error "$tmp/box.obj" \
  "$sonomap" simulate "$tmp/box.obj" --source 1,1,1 --receiver 2,2,2 --rays 10 -o "$tmp/box.obj"
summary "simulate"
