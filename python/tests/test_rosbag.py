"""ROS bags against the real rosbag library (Debian's python3-rosbag, its genpy messages): bags
`sonomap write-bag` writes open in rosbag with the same images, intrinsics, poses and stamps,
whatever the compression; a bag rosbag writes in the layout of TUM RGB-D's (tf/tfMessage,
'/'-prefixed frames, a TF chain, bgr8 color, 16UC1 depth) reads in sonomap with the chained,
interpolated pose."""

import math
import os

import numpy as np
import pytest

import sonomap
from conftest import run_cli

try:
    import genpy.dynamic
    import rosbag
    import rospy
    from geometry_msgs.msg import TransformStamped
    from sensor_msgs.msg import CameraInfo, Image
    from tf2_msgs.msg import TFMessage
except ImportError as e:  # pragma: no cover - depends on the machine
    if os.environ.get("CI") == "true":
        raise
    pytest.skip(f"rosbag is not installed ({e}); scripts/setup installs python3-rosbag",
                allow_module_level=True)


def quaternion_matrix(x, y, z, w):
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@pytest.mark.parametrize("compression", ["none", "bz2", "lz4"])
def test_rosbag_reads_what_sonomap_writes(cli, tmp_path, compression):
    bag_path = tmp_path / "office.bag"
    run_cli(cli, "write-bag", "synthetic:office:3", str(bag_path), "--compression", compression)
    dataset = sonomap.open_dataset("synthetic:office:3")
    with rosbag.Bag(str(bag_path)) as bag:
        info = bag.get_type_and_topic_info()
        assert {t: (v.msg_type, v.message_count) for t, v in info.topics.items()} == {
            "/tf": ("tf2_msgs/TFMessage", 3),
            "/camera/depth/image": ("sensor_msgs/Image", 3),
            "/camera/rgb/image_color": ("sensor_msgs/Image", 3),
            "/camera/rgb/camera_info": ("sensor_msgs/CameraInfo", 3),
        }
        assert bag.get_compression_info().compression == compression
        messages = {}
        for topic, msg, t in bag.read_messages():
            messages.setdefault(topic, []).append((msg, t))
    for i, frame in enumerate(dataset):
        stamp = frame["timestamp_s"]
        depth_msg, t = messages["/camera/depth/image"][i]
        assert depth_msg._md5sum == Image._md5sum
        assert abs(depth_msg.header.stamp.to_sec() - stamp) < 1e-6 and t == depth_msg.header.stamp
        assert depth_msg.encoding == "32FC1" and depth_msg.header.frame_id == "camera"
        depth = np.frombuffer(depth_msg.data, dtype="<f4").reshape(depth_msg.height, depth_msg.width)
        np.testing.assert_array_equal(np.nan_to_num(depth, nan=0.0), frame["depth"])
        assert np.isnan(depth).sum() == (frame["depth"] == 0).sum()
        color_msg, _ = messages["/camera/rgb/image_color"][i]
        assert color_msg.encoding == "rgb8"
        color = np.frombuffer(color_msg.data, dtype=np.uint8).reshape(color_msg.height, color_msg.width, 3)
        np.testing.assert_array_equal(color, frame["color"])
        info_msg, _ = messages["/camera/rgb/camera_info"][i]
        np.testing.assert_array_equal(np.array(info_msg.K).reshape(3, 3), frame["K"])
        assert (info_msg.width, info_msg.height) == (depth_msg.width, depth_msg.height)
        tf_msg, _ = messages["/tf"][i]
        (tf,) = tf_msg.transforms
        assert (tf.header.frame_id, tf.child_frame_id) == ("world", "camera")
        assert tf.header.stamp == depth_msg.header.stamp
        r, p = tf.transform.rotation, tf.transform.translation
        np.testing.assert_allclose(quaternion_matrix(r.x, r.y, r.z, r.w), frame["pose"][:3, :3], atol=1e-12)
        np.testing.assert_allclose([p.x, p.y, p.z], frame["pose"][:3, 3], atol=1e-12)


def transform(t, parent, child, xyz, yaw):
    msg = TransformStamped()
    msg.header.stamp = rospy.Time.from_sec(t)
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = xyz
    msg.transform.rotation.z = math.sin(yaw / 2)
    msg.transform.rotation.w = math.cos(yaw / 2)
    return msg


@pytest.mark.parametrize("compression", ["bz2", "lz4"])
def test_sonomap_reads_a_tum_layout_bag_rosbag_writes(tmp_path, compression):
    # tf/tfMessage, the message of TUM's bags (recorded before tf2): tf2_msgs/TFMessage's layout.
    OldTfMessage = genpy.dynamic.generate_dynamic("tf/tfMessage", TFMessage._full_text)["tf/tfMessage"]
    path = tmp_path / "tum.bag"
    height, width = 6, 8
    with rosbag.Bag(str(path), "w", compression=compression) as bag:
        # /world -> /kinect turns from yaw 0 at x = 0 to yaw 90 deg at x = 1 between 1.0 and 1.1 s;
        # /kinect -> /openni_rgb_optical_frame is fixed (0.5 m up), sent with each as old tf did.
        for t, x, yaw in [(1.0, 0.0, 0.0), (1.1, 1.0, math.pi / 2)]:
            msg = OldTfMessage(transforms=[
                transform(t, "/world", "/kinect", (x, 0, 0), yaw),
                transform(t, "/kinect", "/openni_rgb_optical_frame", (0, 0, 0.5), 0.0),
            ])
            bag.write("/tf", msg, rospy.Time.from_sec(t))
        info = CameraInfo()
        info.header.stamp = rospy.Time.from_sec(1.0)
        info.width, info.height = width, height
        info.K = [6.0, 0, 3.5, 0, 6.0, 2.5, 0, 0, 1]
        bag.write("/camera/rgb/camera_info", info, info.header.stamp)
        bgr = np.zeros((height, width, 3), np.uint8)
        bgr[..., 0] = 200  # blue
        bgr[..., 2] = np.arange(width, dtype=np.uint8)  # red
        color = Image(height=height, width=width, encoding="bgr8", step=3 * width, data=bgr.tobytes())
        color.header.stamp = rospy.Time.from_sec(1.055)
        color.header.frame_id = "/openni_rgb_optical_frame"
        bag.write("/camera/rgb/image_color", color, color.header.stamp)
        mm = (1000 + np.arange(height * width, dtype=np.uint16)).reshape(height, width)
        mm[0, 0] = 0
        depth = Image(height=height, width=width, encoding="16UC1", step=2 * width, data=mm.tobytes())
        depth.header.stamp = rospy.Time.from_sec(1.05)
        depth.header.frame_id = "/openni_rgb_optical_frame"
        bag.write("/camera/depth/image", depth, depth.header.stamp)

    dataset = sonomap.open_dataset(str(path))
    assert len(dataset) == 1
    assert "world -> kinect -> openni_rgb_optical_frame" in dataset.description
    frame = dataset[0]
    assert frame["timestamp_s"] == pytest.approx(1.05, abs=1e-9)
    np.testing.assert_allclose(frame["depth"], mm.astype(np.float32) * np.float32(0.001), rtol=1e-6)
    assert frame["depth"][0, 0] == 0
    np.testing.assert_array_equal(frame["color"], bgr[..., ::-1])
    np.testing.assert_array_equal(frame["K"], np.array(info.K).reshape(3, 3))
    # Halfway: x = 0.5, yaw 45 deg (slerp), then the fixed 0.5 m up.
    c = math.cos(math.pi / 4)
    expected = np.array([[c, -c, 0, 0.5], [c, c, 0, 0], [0, 0, 1, 0.5], [0, 0, 0, 1]])
    np.testing.assert_allclose(frame["pose"], expected, atol=1e-12)


def test_open_dataset_names_bag_topics(cli, tmp_path):
    bag_path = tmp_path / "topics.bag"
    run_cli(cli, "write-bag", "synthetic:office:2", str(bag_path), "--depth-topic", "/depth",
            "--sensor-frame", "cam")
    with pytest.raises(sonomap.Error, match="no depth image messages on /camera/depth/image"):
        sonomap.open_dataset(str(bag_path))
    dataset = sonomap.open_dataset(str(bag_path), depth_topic="/depth", world_frame="world")
    assert len(dataset) == 2 and "world -> cam" in dataset.description
    with pytest.raises(sonomap.Error, match="up to the world frame map"):
        sonomap.open_dataset(str(bag_path), depth_topic="/depth", world_frame="map")


@pytest.mark.parametrize("compression", ["bz2", "lz4"])
def test_sonomap_reads_full_frames_rosbag_compressed(cli, tmp_path, compression):
    # rosbag's own chunking (768 kB) and compressors (roslz4, bz2) on 640x480 frames.
    ours = tmp_path / "ours.bag"
    theirs = tmp_path / "theirs.bag"
    run_cli(cli, "write-bag", "synthetic:office:3", str(ours))
    with rosbag.Bag(str(ours)) as src, rosbag.Bag(str(theirs), "w", compression=compression) as dst:
        for topic, msg, t in src.read_messages():
            dst.write(topic, msg, t)
    expected = sonomap.open_dataset("synthetic:office:3")
    dataset = sonomap.open_dataset(str(theirs))
    assert len(dataset) == 3
    for a, b in zip(dataset, expected):
        np.testing.assert_array_equal(a["depth"], b["depth"])
        np.testing.assert_array_equal(a["color"], b["color"])
        np.testing.assert_allclose(a["pose"], b["pose"], atol=1e-12)
