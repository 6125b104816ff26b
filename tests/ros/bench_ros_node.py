#!/usr/bin/python3
"""The ROS node against the CLI on the same frames, in one script.

    SONOMAP_ROS_NODE=build/apps/sonomap_ros/sonomap_ros SONOMAP_CLI=build/apps/sonomap/sonomap \\
        tests/ros/bench_ros_node.py [dataset] [--frames N] [--no-labels]

Writes the first N frames of the dataset (default ../shared 7-Scenes RedKitchen) into a bag, maps
it with `sonomap map` (every frame; its "mapped ... in X s" wall time of the loop), then starts a
rosmaster and the node (realtime/enabled false: every frame, as the CLI) and publishes the frames
with rospy as fast as the node takes them (the next frame when ~status counts the last one),
timing first publish to last count. Prints both times, frames/s and the ratio node / CLI."""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("SONOMAP_ROS_NODE", str(Path(__file__).resolve().parents[2] / "build/apps/sonomap_ros/sonomap_ros"))
os.environ.setdefault("SONOMAP_CLI", str(Path(__file__).resolve().parents[2] / "build/apps/sonomap/sonomap"))

import test_ros_node as t  # noqa: E402  (the test's master, node and publishing helpers)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("dataset", nargs="?",
                        default=str(Path(__file__).resolve().parents[3] / "shared/data/7scenes-redkitchen"))
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--no-labels", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bag = tmp / "frames.bag"
        subprocess.run([t.CLI, "write-bag", args.dataset, str(bag), "--frames", f"0:{args.frames}"],
                       check=True, capture_output=True)
        flags = ["--no-labels"] if args.no_labels else []
        done = subprocess.run([t.CLI, "map", str(bag), "-o", str(tmp / "cli"), "--no-renders", *flags],
                              check=True, capture_output=True, text=True)
        m = re.search(r"mapped \d+ of \d+ frames \(\d+ points\) in ([0-9.]+) s", done.stdout)
        cli_s = float(m.group(1)) if m else float("nan")
        frames = t.bag_frames(bag)
        (tmp / "home").mkdir()
        env, master = t.start_master(tmp / "home")
        params = {"output_dir": str(tmp / "ros"), "sync": "exact", "save_on_exit": False,
                  "publish_period_s": 0.0, "acoustics_period_s": 0.0, "realtime": {"enabled": False}}
        if args.no_labels:
            params["perception"] = {"enabled": False}
        node = t.Node(env, "sonomap_bench", params, tmp)
        node.wait_ready()
        pubs = t.publishers()
        t.wait_connected(pubs.values(), node)
        start = time.perf_counter()
        for k, frame in enumerate(frames):
            t.publish_frame(pubs, frame)
            t.wait_for(lambda: node.status["frames_received"] == k + 1, 120, f"frame {k}")
        node_s = time.perf_counter() - start
        node.stop()
        t.rospy.signal_shutdown("bench done")
        master.terminate()
        master.wait(timeout=10)
    n = len(frames)
    print(f"CLI  {n} frames in {cli_s:6.2f} s: {n / cli_s:5.2f} frames/s (sonomap map, offline)")
    print(f"node {n} frames in {node_s:6.2f} s: {n / node_s:5.2f} frames/s (rospy publisher, one frame at a time;"
          f" includes 50 ms between TF and images per frame)")
    paced_s = node_s - 0.05 * n  # the publisher's pause between each TF and its images
    print(f"node / CLI time: {node_s / cli_s:.2f} ({paced_s / cli_s:.2f} without the publisher's pauses)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
