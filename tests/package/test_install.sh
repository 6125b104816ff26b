#!/usr/bin/env bash
# Installs the build into a temporary prefix, builds tests/package/consumer against it with
# find_package(sonomap), and runs it with the source tree's data hidden: the installed package
# must stand on its own (docs/DEVELOPING.md, "Using the library").
# Usage: test_install.sh <build dir> <source dir> <c++ compiler> [extra CXX flags]
set -euo pipefail
build_dir=$1 source_dir=$2 cxx=$3 flags=${4:-}
tmp=$(mktemp -d /tmp/sonomap-package-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix
cmake --install "$build_dir" --prefix "$prefix" >/dev/null
for f in lib/libsonomap_map.a lib/cmake/sonomap/sonomapConfig.cmake include/sonomap/map/voxel_map.hpp \
         share/sonomap/materials/materials.json share/sonomap/labels/ade20k_to_acoustic.csv; do
  [[ -e $prefix/$f ]] || { echo "test_install: $prefix/$f was not installed" >&2; exit 1; }
done
cmake -S "$source_dir/tests/package/consumer" -B "$tmp/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags" \
  -DCMAKE_PREFIX_PATH="$prefix" >"$tmp/configure.log" 2>&1 || { cat "$tmp/configure.log" >&2; exit 1; }
cmake --build "$tmp/build" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log" >&2; exit 1; }
out=$(env -u SONOMAP_DATA "$tmp/build/consumer")
echo "$out"
[[ $out == "consumer ok: data $prefix/share/sonomap, "* ]] || {
  echo "test_install: the consumer did not read the installed data" >&2; exit 1; }
# The Python module, when this build made one: importable from the prefix, reading its data.
shopt -s nullglob
modules=("$prefix"/lib/python3*/dist-packages/sonomap*.so)
if ((${#modules[@]})); then
  site=$(dirname "${modules[0]}")
  [[ -e $site/sonomap.pyi ]] || { echo "test_install: $site/sonomap.pyi was not installed" >&2; exit 1; }
  py=$(cd /tmp && env -u SONOMAP_DATA PYTHONPATH="$site" /usr/bin/python3 -c \
    'import sonomap; print(sonomap.__file__, sonomap.data_dir())')
  echo "python: $py"
  [[ $py == "$site/"*" $prefix/share/sonomap" ]] || {
    echo "test_install: the installed Python module did not read the installed data" >&2; exit 1; }
fi
# A library-only configure needs neither CLI11 nor Google Benchmark nor GoogleTest.
cmake -S "$source_dir" -B "$tmp/libonly" -G Ninja -DSONOMAP_BUILD_APPS=OFF -DSONOMAP_BUILD_TESTS=OFF \
  -DSONOMAP_BUILD_BENCHMARKS=OFF -DSONOMAP_PYTHON=OFF >"$tmp/libonly.log" 2>&1 || {
  cat "$tmp/libonly.log" >&2; exit 1; }
grep -q "^CLI11_DIR\|^benchmark_DIR\|^GTest_DIR" "$tmp/libonly/CMakeCache.txt" && {
  echo "test_install: a library-only configure looked for CLI11, benchmark or GTest" >&2; exit 1; }
echo "library-only configure: ok"
