#!/usr/bin/python3
"""Map.voxels() on a large map, against the library's own full walk of the same map.

    PYTHONPATH=build/python python/bench/bench_voxels.py MAP.smap [--repeat 7] [--processes 9]

Build a large map first, e.g. 930 k occupied among 16.7 M observed voxels:
    sonomap map ../shared/data/7scenes-redkitchen --no-labels --resolution 0.008 --no-renders \\
        --mesh none -o /tmp/big8mm
The baseline, in the same process, is Map.stats() (one C++ walk over every observed voxel that
only counts): voxels() does that walk plus writing seven arrays. Prints the first call (median and
range over --processes fresh processes, numpy imported first, as any numpy script has it), the
median of repeated calls (each reusing the area the previous result released) and the ratio.
numpy's own import (about 60 ms) is timed apart: pybind11 imports numpy at the first array it
makes, so a first call without `import numpy` before it pays for the import."""

import argparse
import statistics
import subprocess
import sys
import time


def median_ms(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def first_call(path):
    """One process's first voxels() call, in ms, after importing numpy."""
    start = time.perf_counter()
    import numpy  # noqa: F401
    numpy_ms = (time.perf_counter() - start) * 1e3
    import sonomap

    m = sonomap.load_map(path)
    start = time.perf_counter()
    v = m.voxels()
    voxels_ms = (time.perf_counter() - start) * 1e3
    # Reference for the fresh-page cost: a new numpy array of the result's size, written once.
    nbytes = sum(a.nbytes for a in v.values())
    start = time.perf_counter()
    numpy.ones(nbytes, numpy.uint8)
    ones_ms = (time.perf_counter() - start) * 1e3
    print(f"{voxels_ms:.3f} {numpy_ms:.3f} {ones_ms:.3f} {nbytes}")


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("map")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--processes", type=int, default=9)
    parser.add_argument("--first-call-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.first_call_only:
        first_call(args.map)
        return 0
    firsts, numpy_imports, ones = [], [], []
    for _ in range(args.processes):
        out = subprocess.run([sys.executable, __file__, args.map, "--first-call-only"],
                             check=True, capture_output=True, text=True).stdout.split()
        firsts.append(float(out[0]))
        numpy_imports.append(float(out[1]))
        ones.append(float(out[2]))
        result_mb = int(out[3]) / 1e6

    import numpy  # noqa: F401
    import sonomap

    m = sonomap.load_map(args.map)
    s = m.stats()
    m.voxels()
    voxels_ms = median_ms(m.voxels, args.repeat)
    stats_ms = median_ms(m.stats, args.repeat)
    print(f"{args.map}: {s['occupied_voxels']} occupied, {s['observed_voxels']} observed voxels")
    print(f"import numpy  median {statistics.median(numpy_imports):7.1f} ms (not part of the calls "
          f"below)")
    print(f"Map.voxels()  first call median {statistics.median(firsts):7.1f} ms, "
          f"{min(firsts):.1f}-{max(firsts):.1f} ms over {args.processes} processes (fresh pages)")
    print(f"numpy.ones    first call median {statistics.median(ones):7.1f} ms, "
          f"{min(ones):.1f}-{max(ones):.1f} ms: a fresh {result_mb:.0f} MB array written once "
          f"(the machine's fresh-page cost, for reference)")
    print(f"Map.voxels()  median {voxels_ms:7.1f} ms over {args.repeat} runs (the previous "
          f"result released)")
    print(f"Map.stats()   median {stats_ms:7.1f} ms (baseline: the library's walk, counting only)")
    print(f"ratio voxels / stats {voxels_ms / stats_ms:7.2f}, first call / stats "
          f"{statistics.median(firsts) / stats_ms:7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
