"""The ROS 1 node against a real ROS master (Debian's rosmaster) and rospy publishers: frames of
a bag published as a sensor would (TF, depth, color, camera_info) give the map `sonomap map`
makes of the same bag; the voxel cloud, markers, status and acoustics topics; the save and reset
services; bad parameters; point-cloud input."""

import json
import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

try:
    import rosbag
    import rosgraph
    import rospy
    from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray
except ImportError as e:  # pragma: no cover - depends on the machine
    if os.environ.get("CI") == "true":
        raise
    pytest.skip(f"rospy / rosmaster not installed ({e}); scripts/setup installs them",
                allow_module_level=True)

NODE = os.environ.get("SONOMAP_ROS_NODE", "")
CLI = os.environ.get("SONOMAP_CLI", "")
if not (NODE and Path(NODE).exists() and CLI):
    if os.environ.get("CI") == "true":
        pytest.fail("SONOMAP_ROS_NODE / SONOMAP_CLI not set (CI=true): run through ctest",
                    pytrace=False)
    pytest.skip("SONOMAP_ROS_NODE is not set (ctest sets it when the node is built)",
                allow_module_level=True)

FRAMES = 6


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def start_master(home):
    """A rosmaster on a free port, this process's rospy node on it; (env for the node, process)."""
    uri = f"http://127.0.0.1:{free_port()}"
    env = dict(os.environ, ROS_MASTER_URI=uri, ROS_HOME=str(home), ROS_LOG_DIR=str(home / "log"),
               ROS_IP="127.0.0.1")
    os.environ.update(ROS_MASTER_URI=uri, ROS_HOME=str(home), ROS_IP="127.0.0.1")
    proc = subprocess.Popen(["rosmaster", "--core", "-p", uri.rsplit(":", 1)[1]], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for(lambda: rosgraph.is_master_online(uri), 30, "rosmaster")
    rospy.init_node("sonomap_test", anonymous=True, disable_signals=True)
    return env, proc


@pytest.fixture(scope="module")
def master(tmp_path_factory):
    env, proc = start_master(tmp_path_factory.mktemp("ros_home"))
    yield env
    rospy.signal_shutdown("tests done")
    proc.terminate()
    proc.wait(timeout=10)


@pytest.fixture(scope="module")
def office_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bag")
    bag = folder / "office.bag"
    subprocess.run([CLI, "write-bag", f"synthetic:office:{FRAMES}", str(bag)], check=True,
                   capture_output=True)
    return bag


def bag_frames(bag_path):
    """[(tf, depth, color, info)] as rospy message objects, one tuple per frame."""
    classes = {"/tf": TFMessage, "/camera/depth/image": Image, "/camera/rgb/image_color": Image,
               "/camera/rgb/camera_info": CameraInfo}
    frames, current = [], {}
    with rosbag.Bag(str(bag_path)) as bag:
        for topic, raw, _ in bag.read_messages(raw=True):
            msg = classes[topic]()
            msg.deserialize(raw[1])
            current[topic] = msg
            if topic == "/camera/rgb/camera_info":
                frames.append(tuple(current[t] for t in classes))
                current = {}
    return frames


class Node:
    def __init__(self, env, name, params, tmp_path):
        self.name = name
        master = rosgraph.Master("/sonomap_test")
        for key, value in params.items():
            master.setParam(f"/{name}/{key}", value)
        self.log_path = tmp_path / f"{name}.log"
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen([NODE, f"__name:={name}"], env=env, stdout=self.log,
                                     stderr=subprocess.STDOUT)
        self.status = None
        rospy.Subscriber(f"/{name}/status", String, self._on_status)

    def _on_status(self, msg):
        self.status = json.loads(msg.data)

    def wait_ready(self):
        wait_for(lambda: self.status is not None or self.proc.poll() is not None, 60,
                 f"{self.name} to start")
        assert self.proc.poll() is None, self.output()

    def stop(self):
        self.proc.send_signal(signal.SIGINT)
        code = self.proc.wait(timeout=300)
        self.log.close()
        return code

    def output(self):
        if not self.log.closed:
            self.log.flush()
        return self.log_path.read_text()


def publishers():
    pubs = {
        "/tf": rospy.Publisher("/tf", TFMessage, queue_size=100),
        "/camera/depth/image": rospy.Publisher("/camera/depth/image", Image, queue_size=100),
        "/camera/rgb/image_color": rospy.Publisher("/camera/rgb/image_color", Image, queue_size=100),
        "/camera/rgb/camera_info": rospy.Publisher("/camera/rgb/camera_info", CameraInfo, queue_size=100),
    }
    return pubs


def publish_frame(pubs, frame):
    """One frame as a driver sends it: its TF first, then depth, color and camera_info."""
    tf, depth, color, info = frame
    pubs["/tf"].publish(tf)
    time.sleep(0.05)
    pubs["/camera/depth/image"].publish(depth)
    pubs["/camera/rgb/image_color"].publish(color)
    pubs["/camera/rgb/camera_info"].publish(info)


def wait_connected(pubs, node):
    """Until `node` itself is subscribed to each publisher (rospy keeps one publisher per topic in
    this process, so connections of an earlier node may still be counted)."""
    wait_for(lambda: all(p.impl.has_connection("/" + node.name) for p in pubs), 30,
             f"{node.name} to subscribe")


def info_lines(smap):
    out = subprocess.run([CLI, "info", str(smap)], check=True, capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if line.startswith(("resolution", "bounds", "voxels"))]


def test_node_maps_published_frames_like_the_cli(master, office_bag, tmp_path):
    out_dir = tmp_path / "ros_out"
    node = Node(master, "sonomap", {
        "output_dir": str(out_dir), "sync": "exact", "publish_period_s": 0.2,
        "realtime": {"enabled": False}, "perception": {"enabled": False},
        "output": {"render_map": False},
    }, tmp_path)
    node.wait_ready()
    pubs = publishers()
    wait_connected(pubs.values(), node)
    clouds, markers = [], []
    rospy.Subscriber("/sonomap/voxels", PointCloud2, clouds.append)
    rospy.Subscriber("/sonomap/markers", MarkerArray, markers.append)
    for k, frame in enumerate(bag_frames(office_bag)):
        publish_frame(pubs, frame)
        wait_for(lambda: node.status["frames_received"] == k + 1, 60, f"frame {k}")
    assert node.status == {"frames_received": FRAMES, "frames_added": FRAMES, "skipped_no_pose": 0,
                           "skipped_bad": 0, "error": ""}, node.output()

    wait_for(lambda: clouds and clouds[-1].width > 0 and markers, 30, "voxels and markers")
    cloud = clouds[-1]
    assert [f.name for f in cloud.fields] == ["x", "y", "z", "rgb", "confidence", "material"]
    assert cloud.header.frame_id == "world" and cloud.point_step == 24
    assert cloud.row_step == cloud.width * 24 and len(cloud.data) == cloud.row_step
    cubes = [m for m in markers[-1].markers if m.action == m.ADD]
    assert cubes and all(m.type == m.CUBE_LIST and abs(m.scale.x - 0.05) < 1e-9 for m in cubes)

    # The CLI's map of the same bag (every frame, no labels) is what the node must end with.
    cli_dir = tmp_path / "cli"
    subprocess.run([CLI, "map", str(office_bag), "-o", str(cli_dir), "--no-labels", "--no-renders"],
                   check=True, capture_output=True)
    occupied = int(info_lines(cli_dir / "map.smap")[2].split(":")[1].split()[0])
    # The last frame's integration may still be running when its status arrives: a cloud
    # published once it is done has every occupied voxel of that map.
    wait_for(lambda: clouds and clouds[-1].width == occupied, 60,
             f"a voxel cloud of all {occupied} occupied voxels")

    save = rospy.ServiceProxy("/sonomap/save", Trigger)
    saved = save()
    assert saved.success, saved.message
    assert (out_dir / "map.smap").exists() and (out_dir / "config.yaml").exists()
    shutil.move(str(out_dir / "map.smap"), str(tmp_path / "saved.smap"))
    assert (tmp_path / "saved.smap").read_bytes() == (cli_dir / "map.smap").read_bytes()

    assert node.stop() == 0, node.output()
    # The node's final map equals the CLI's.
    assert info_lines(out_dir / "map.smap") == info_lines(cli_dir / "map.smap")
    assert (out_dir / "map.smap").read_bytes() == (cli_dir / "map.smap").read_bytes()


def test_reset_clears_the_map_and_the_counts(master, office_bag, tmp_path):
    node = Node(master, "sonomap_reset", {
        "output_dir": str(tmp_path / "out"), "sync": "exact", "save_on_exit": False,
        "realtime": {"enabled": False}, "perception": {"enabled": False},
    }, tmp_path)
    node.wait_ready()
    pubs = publishers()
    wait_connected(pubs.values(), node)
    publish_frame(pubs, bag_frames(office_bag)[0])
    wait_for(lambda: node.status["frames_added"] == 1, 60, "one frame")
    reset = rospy.ServiceProxy("/sonomap_reset/reset", Trigger)()
    assert reset.success and reset.message == "map cleared"
    wait_for(lambda: node.status["frames_received"] == 0, 10, "the counts to clear")
    assert node.stop() == 0, node.output()
    assert not (tmp_path / "out").exists()  # save_on_exit false


def test_frames_without_tf_are_counted_not_mapped(master, office_bag, tmp_path):
    node = Node(master, "sonomap_notf", {
        "world_frame": "map", "sync": "exact", "save_on_exit": False, "tf_timeout_s": 0.05,
        "realtime": {"enabled": False}, "perception": {"enabled": False},
    }, tmp_path)
    node.wait_ready()
    pubs = publishers()
    wait_connected(pubs.values(), node)
    _, depth, color, info = bag_frames(office_bag)[1]
    for topic, msg in (("/camera/depth/image", depth), ("/camera/rgb/image_color", color),
                       ("/camera/rgb/camera_info", info)):
        pubs[topic].publish(msg)
    wait_for(lambda: node.status["frames_received"] == 1, 60, "the frame")
    assert node.status["skipped_no_pose"] == 1 and node.status["frames_added"] == 0
    assert node.stop() == 0
    assert "no pose of 'camera' in 'map'" in node.output()


def test_point_cloud_input(master, tmp_path):
    import struct

    node = Node(master, "sonomap_cloud", {
        "input_cloud": True, "save_on_exit": True, "output_dir": str(tmp_path / "out"),
        "realtime": {"enabled": False}, "perception": {"enabled": False},
        "output": {"render_map": False, "mesh": "none", "acoustics": False},
    }, tmp_path)
    node.wait_ready()
    cloud_pub = rospy.Publisher("/cloud", PointCloud2, queue_size=10)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=10)
    wait_connected([cloud_pub, tf_pub], node)
    from geometry_msgs.msg import TransformStamped
    stamp = rospy.Time(5, 0)
    tf = TransformStamped()
    tf.header.stamp, tf.header.frame_id, tf.child_frame_id = stamp, "world", "lidar"
    tf.transform.rotation.w = 1.0
    tf_pub.publish(TFMessage(transforms=[tf]))
    time.sleep(0.1)
    # A 10 x 10 wall of points 2 m ahead (z) at voxel centres, 5 cm apart, red; one NaN point.
    points = [(0.05 * i + 0.025, 0.05 * j + 0.025, 2.025) for i in range(10) for j in range(10)]
    points.append((float("nan"),) * 3)
    fields = [PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32, count=1)
              for k, n in enumerate("xyz")] + [PointField(name="rgb", offset=12, datatype=PointField.UINT32, count=1)]
    msg = PointCloud2(height=1, width=len(points), fields=fields, is_bigendian=False, point_step=16,
                      row_step=16 * len(points), is_dense=False,
                      data=b"".join(struct.pack("<3fI", *p, 0xFF0000) for p in points))
    msg.header.stamp, msg.header.frame_id = stamp, "lidar"
    cloud_pub.publish(msg)
    wait_for(lambda: node.status["frames_added"] == 1, 60, "the cloud")
    assert node.stop() == 0, node.output()
    lines = info_lines(tmp_path / "out" / "map.smap")
    assert "100 occupied" in lines[2], lines


def test_bad_parameters_are_named(master, tmp_path):
    node = Node(master, "sonomap_bad", {"map": {"resolution_m": -1.0}}, tmp_path)
    assert node.proc.wait(timeout=60) == 1
    node.log.close()
    out = node.output()
    assert "map.resolution_m" in out and "sonomap_bad" in out, out
    node = Node(master, "sonomap_bad2", {"map": {"resolution": 0.05}}, tmp_path)
    assert node.proc.wait(timeout=60) == 1
    node.log.close()
    assert "resolution" in node.output()


def test_labelled_map_and_acoustics_with_the_default_network(master, tmp_path):
    shared = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "7scenes-redkitchen"
    models = subprocess.run([CLI, "models", "list"], capture_output=True, text=True).stdout
    if not shared.is_dir() or "mosaic_r3_s4" not in models:
        if os.environ.get("CI") == "true":
            pytest.fail("../shared/data/7scenes-redkitchen and an installed model present in CI")
        pytest.skip("needs ../shared/data/7scenes-redkitchen and a model (scripts/setup)")
    bag = tmp_path / "kitchen.bag"
    subprocess.run([CLI, "write-bag", str(shared), str(bag), "--frames", "0:4"], check=True,
                   capture_output=True)
    out_dir = tmp_path / "ros_out"
    node = Node(master, "sonomap_labels", {
        "output_dir": str(out_dir), "sync": "exact", "acoustics_period_s": 0.5,
        "realtime": {"enabled": False}, "output": {"render_map": False},
    }, tmp_path)
    node.wait_ready()
    pubs = publishers()
    wait_connected(pubs.values(), node)
    acoustics = []
    rospy.Subscriber("/sonomap_labels/acoustics", String, acoustics.append)
    for k, frame in enumerate(bag_frames(bag)):
        publish_frame(pubs, frame)
        wait_for(lambda: node.status["frames_received"] == k + 1, 120, f"frame {k}")
    wait_for(lambda: acoustics, 60, "the acoustic report")
    report = json.loads(acoustics[-1].data)
    assert report["volume_m3"] > 0 and report["materials"], report
    assert node.stop() == 0, node.output()
    cli_dir = tmp_path / "cli"
    subprocess.run([CLI, "map", str(bag), "-o", str(cli_dir), "--no-renders"], check=True,
                   capture_output=True)
    assert (out_dir / "map.smap").read_bytes() == (cli_dir / "map.smap").read_bytes()


def test_approximate_sync_pairs_images_a_few_ms_apart(master, office_bag, tmp_path):
    # A real sensor stamps depth and color apart; the default policy pairs them within 20 ms.
    node = Node(master, "sonomap_approx", {
        "save_on_exit": False, "realtime": {"enabled": False}, "perception": {"enabled": False},
    }, tmp_path)
    node.wait_ready()
    pubs = publishers()
    wait_connected(pubs.values(), node)
    frames = bag_frames(office_bag)
    for tf, depth, color, info in frames:
        color.header.stamp += rospy.Duration(0.007)
        info.header.stamp = color.header.stamp
        publish_frame(pubs, (tf, depth, color, info))
        time.sleep(0.2)
    # ApproximateTime emits a set once a later message shows it is the best one: all but the
    # last frame, or all of them.
    wait_for(lambda: node.status["frames_added"] >= len(frames) - 1, 60, "the paired frames")
    assert node.status["skipped_bad"] == 0 and node.status["skipped_no_pose"] == 0
    assert node.stop() == 0, node.output()
