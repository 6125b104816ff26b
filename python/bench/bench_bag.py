#!/usr/bin/python3
"""Reading frames from ROS bags against the dataset folder and against rosbag, in one script.

    PYTHONPATH=build/python python/bench/bench_bag.py [dataset] [--frames N] [--cli PATH]

Writes the first N frames of the dataset (default ../shared 7-Scenes RedKitchen) into a bag per
compression with `sonomap write-bag`, then times, in this process: sonomap reading every frame
from the folder (PNG/JPEG decoding, the baseline), sonomap reading them from each bag (open
scans the bag once; then depth, color and pose per frame), and Debian's rosbag library reading
and deserializing the same bag's messages (the reference reader). Prints frames/s and ratios."""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import sonomap

ROOT = Path(__file__).resolve().parents[2]


def read_all(path: str) -> tuple[float, int]:
    start = time.perf_counter()
    dataset = sonomap.open_dataset(path)
    n = 0
    for frame in dataset:
        n += frame["depth"].shape[0] > 0
    return time.perf_counter() - start, n


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("dataset", nargs="?", default=str(ROOT.parent / "shared/data/7scenes-redkitchen"))
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--cli", default=str(ROOT / "build/apps/sonomap/sonomap"))
    args = parser.parse_args()
    try:
        import rosbag
    except ImportError:
        rosbag = None
        print("rosbag not installed (python3-rosbag): no reference timing")

    folder_s, n = read_all(args.dataset)
    print(f"folder  {n} frames in {folder_s:.2f} s: {n / folder_s:6.1f} frames/s (baseline)")
    with tempfile.TemporaryDirectory() as tmp:
        for compression in ("none", "lz4", "bz2"):
            bag = Path(tmp) / f"{compression}.bag"
            start = time.perf_counter()
            subprocess.run([args.cli, "write-bag", args.dataset, str(bag), "--frames", f"0:{args.frames}",
                            "--compression", compression], check=True, capture_output=True)
            write_s = time.perf_counter() - start
            read_s, m = read_all(str(bag))
            line = (f"bag {compression:4s} {bag.stat().st_size / 1e6:6.1f} MB, written in {write_s:5.2f} s; "
                    f"sonomap reads {m} frames in {read_s:5.2f} s: {m / read_s:6.1f} frames/s "
                    f"({folder_s / n * m / read_s:4.2f}x the folder)")
            if rosbag is not None:
                start = time.perf_counter()
                with rosbag.Bag(str(bag)) as b:
                    count = sum(1 for _ in b.read_messages())
                ref_s = time.perf_counter() - start
                line += f"; rosbag {count} messages in {ref_s:5.2f} s ({ref_s / read_s:4.2f}x sonomap's time)"
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
