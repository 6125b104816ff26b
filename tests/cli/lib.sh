# shellcheck shell=bash
# Helpers shared by the CLI test scripts; source it with `. "$(dirname "$0")/lib.sh"`.
# Every check prints "ok   <what>" or "FAIL <what>" and is counted; `summary` ends the script with a
# non-zero status when any check failed.

# A fresh scratch folder per run, removed on exit (a script may replace the trap, keeping the rm).
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0
failed=0
ok() { passed=$((passed + 1)); echo "ok   $1"; }
fail() { failed=$((failed + 1)); echo "FAIL $1"; }
check() {  # check <description> <command...>: ok when the command succeeds
  local what=$1
  shift
  if "$@"; then ok "$what"; else fail "$what"; fi
}
# expect_error <substring> <command...>: non-zero exit and the substring on stderr.
expect_error() {
  local needle=$1
  shift
  local err
  err=$("$@" 2>&1 >/dev/null)
  local rc=$?
  [ $rc -ne 0 ] && grep -qF -- "$needle" <<<"$err"
}
# is_png <file>: the file starts with the PNG signature.
is_png() { [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ]; }
# A uniform PNG written byte by byte (no image library needed).
png() {  # png <path> <width> <height> <bits 8|16> <channels 1|3> <value>
  python3 - "$@" <<'PY'
import struct, sys, zlib
path, w, h, bits, channels, value = sys.argv[1], *map(int, sys.argv[2:])
px = value.to_bytes(bits // 8, "big") * channels
raw = b"".join(b"\0" + px * w for _ in range(h))
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
ihdr = struct.pack(">IIBBBBB", w, h, bits, {1: 0, 3: 2}[channels], 0, 0, 0)
open(path, "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
PY
}
# summary [<name>]: the totals line ("<name>: N passed, M failed"); fails when any check failed, so
# as the last command it sets the script's exit status.
# shellcheck disable=SC2120  # the name is optional: some scripts print bare totals
summary() {
  echo "${1:+$1: }$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
