#!/usr/bin/python3
"""Map.voxels() on a large map, against the library's own full walk of the same map.

    PYTHONPATH=build/python python/bench/bench_voxels.py MAP.smap [--repeat 7]

Build a large map first, e.g. 930 k occupied among 16.7 M observed voxels:
    sonomap map ../shared/data/7scenes-redkitchen --no-labels --resolution 0.008 --no-renders \\
        --mesh none -o /tmp/big8mm
The baseline, in the same process, is Map.stats() (one C++ walk over every observed voxel that
only counts): voxels() does that walk plus writing seven arrays. Prints the first call, the median
of repeated calls (each reusing the area the previous result released) and the ratio."""

import argparse
import statistics
import sys
import time

import sonomap


def median_ms(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("map")
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    m = sonomap.load_map(args.map)
    s = m.stats()
    # The first call maps fresh pages; later ones refill the area the previous result released.
    start = time.perf_counter()
    m.voxels()
    first_ms = (time.perf_counter() - start) * 1e3
    voxels_ms = median_ms(m.voxels, args.repeat)
    stats_ms = median_ms(m.stats, args.repeat)
    print(f"{args.map}: {s['occupied_voxels']} occupied, {s['observed_voxels']} observed voxels")
    print(f"Map.voxels()  first call {first_ms:7.1f} ms (fresh pages)")
    print(f"Map.voxels()  median {voxels_ms:7.1f} ms over {args.repeat} runs (the previous "
          f"result released)")
    print(f"Map.stats()   median {stats_ms:7.1f} ms (baseline: the library's walk, counting only)")
    print(f"ratio voxels / stats {voxels_ms / stats_ms:7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
