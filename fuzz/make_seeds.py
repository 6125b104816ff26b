#!/usr/bin/env python3
"""Writes the small seed corpus of the fuzz targets (fuzz/corpus/<target>/). Run from anywhere;
the output is deterministic, so re-running it leaves the committed files unchanged."""
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def put(target, name, data):
    folder = os.path.join(HERE, "corpus", target)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def smap(blocks, resolution=0.05, version=2):
    """A .smap file (include/sonomap/map/map_file.hpp), version 2 or the older 1. blocks: list of
    (key, {voxel index: (log_odds, attributes or None)}) with attributes (r, g, b, count, hist[9])."""
    header = b"SONOMAP\0" + struct.pack("<II", version, 76)
    header += struct.pack("<6d", resolution, 0.7, 0.4, 0.1192, 0.971, 0.5)
    header += struct.pack("<Q", len(blocks))
    out = header + struct.pack("<I", zlib.crc32(header))
    payload = b""
    for key, voxels in sorted(blocks):
        payload += struct.pack("<3i", *key)
        observed = [0] * 8
        attributed = [0] * 8
        for i in voxels:
            observed[i // 64] |= 1 << (i % 64)
            if voxels[i][1] is not None:
                attributed[i // 64] |= 1 << (i % 64)
        payload += struct.pack("<8Q", *observed)
        payload += b"".join(struct.pack("<f", voxels[i][0]) for i in sorted(voxels))
        payload += struct.pack("<8Q", *attributed)
        for i in sorted(voxels):
            a = voxels[i][1]
            if a is not None:
                r, g, b, n, hist = a
                layout = "<3IH9H" if version == 1 else "<3HB9B"
                payload += struct.pack(layout, r * n, g * n, b * n, n, *hist)
    return out + payload + struct.pack("<I", zlib.crc32(payload)) + b"SMAPEND\0"


hist = [0, 3, 0, 0, 0, 0, 0, 0, 1]
put("map_file", "empty.smap", smap([]))
put("map_file", "one_block.smap", smap([((0, 0, 0), {0: (0.85, (200, 10, 10, 2, hist)), 9: (-0.4, None)})]))
put("map_file", "three_blocks.smap",
    smap([((-1, 0, 2), {511: (2.0, (1, 2, 3, 1, [1] + [0] * 8))}),
          ((0, 0, 0), {64: (-2.0, None), 65: (3.5, (255, 255, 255, 4, [0] * 7 + [4, 0]))}),
          ((5, -7, 1), {i: (0.4 * (i % 5 - 2), None) for i in range(0, 512, 37)})], 0.02))
put("map_file", "version1.smap",
    smap([((0, 0, 0), {0: (0.85, (200, 10, 10, 1000, [600, 3, 0, 0, 0, 0, 0, 0, 1]))})], version=1))

put("obj", "triangle.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl concrete\nf 1 2 3\n")
put("obj", "quad_colors.obj",
    "# a quad with vertex colors\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\n"
    "usemtl thick glass\nf 1/1/1 2/2/2 3/3/3 4/4/4\nusemtl wood\nf -4//1 -2//1 -1//1\n")

ply_header = ("ply\nformat {fmt} 1.0\ncomment material 0 concrete\ncomment material 1 carpet\n"
              "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              "element face 2\nproperty list uchar int vertex_indices\nproperty uchar material\n"
              "end_header\n")
verts = [(0, 0, 0, 255, 0, 0), (1, 0, 0, 0, 255, 0), (1, 1, 0, 0, 0, 255), (0, 1, 0, 9, 9, 9)]
faces = [([0, 1, 2], 0), ([0, 2, 3], 1)]
body = "".join("%g %g %g %d %d %d\n" % v for v in verts)
body += "".join("3 %s %d\n" % (" ".join(map(str, f)), m) for f, m in faces)
put("ply", "ascii.ply", ply_header.format(fmt="ascii") + body)
for fmt, e in (("binary_little_endian", "<"), ("binary_big_endian", ">")):
    b = b"".join(struct.pack(e + "3f3B", *v) for v in verts)
    b += b"".join(struct.pack(e + "B3iB", 3, *f, m) for f, m in faces)
    put("ply", fmt + ".ply", ply_header.format(fmt=fmt).encode() + b)
put("ply", "category.ply",
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
    "property double z\nelement face 1\nproperty list uchar uint vertex_index\n"
    "property int category\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 255\n")

# tum_lists: first byte odd = groundtruth.txt, even = rgb.txt / depth.txt.
put("tum_lists", "rgb.txt",
    "\0# color images\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n"
    "1305031102.175304 rgb/1305031102.175304.png\n1305031102.211214 rgb/1305031102.211214.png\n")
put("tum_lists", "groundtruth.txt",
    "\1# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"
    "1305031098.6659 1.3563 0.6305 1.6380 0.6132 0.5962 -0.3311 -0.3986\n"
    "1305031098.6758 1.3543 0.6306 1.6360 0.6129 0.5966 -0.3316 -0.3980\n")

# pose: first byte odd = camera-intrinsics.txt (3x3), even = frame pose (4x4).
put("pose", "pose.txt",
    "\0 9.9935108e-001 -2.4626490e-002 -2.5769897e-002 1.0353543e-002\n"
    " 2.9093571e-002 9.7001159e-001 2.4148282e-001 -6.4567995e-002\n"
    " 1.9051182e-002 -2.4197723e-001 9.7012651e-001 -1.6493550e-001\n"
    " 0.0000000e+000 0.0000000e+000 0.0000000e+000 1.0000000e+000\n")
put("pose", "intrinsics.txt", "\1585 0 320\n0 585 240\n0 0 1\n")

put("map_config", "example.yaml",
    "input:\n  frames: \"0:50\"\n  stride_px: 2\nmap:\n  resolution_m: 0.05\n  threads: 2\n"
    "  extent_m: [-10, -10, -2, 10, 10, 4]\nperception:\n  enabled: false\n  crf_mode: lab\n"
    "output:\n  mesh: obj\n  render_frames: [0, 10]\ncheckpoint:\n  every_frames: 25\n")
put("map_config", "empty.yaml", "{}\n")


def rosbag(compression, depth_encoding="16UC1"):
    """A ROS bag 2.0 (src/io/rosbag_format.hpp) of one 4x3 RGB-D frame: /tf world -> camera,
    depth, rgb8 color and camera_info, in one chunk (none or bz2), then index and chunk info."""
    import bz2

    def record(fields, data):
        header = b"".join(struct.pack("<I", len(k) + 1 + len(v)) + k + b"=" + v for k, v in fields)
        return struct.pack("<I", len(header)) + header + struct.pack("<I", len(data)) + data

    def string(s):
        return struct.pack("<I", len(s)) + s

    def header(seq, frame):
        return struct.pack("<III", seq, 1, 500000000) + string(frame)

    u32, time = (lambda v: struct.pack("<I", v)), struct.pack("<II", 1, 500000000)
    types = [(b"/tf", b"tf2_msgs/TFMessage", b"94810edda583a504dfda3829e70d7eec"),
             (b"/camera/depth/image", b"sensor_msgs/Image", b"060021388200f6f0f447d0fcd9c64743"),
             (b"/camera/rgb/image_color", b"sensor_msgs/Image", b"060021388200f6f0f447d0fcd9c64743"),
             (b"/camera/rgb/camera_info", b"sensor_msgs/CameraInfo", b"c9a58c1b0b154e0e6da7578cb991d214")]
    depth_px = (struct.pack("<12H", *range(1000, 1012)) if depth_encoding == "16UC1"
                else struct.pack("<12f", *[1.0 + 0.01 * i for i in range(12)]))
    messages = [
        u32(1) + header(0, b"world") + string(b"camera") + struct.pack("<7d", 0, 0, 1, 0, 0, 0, 1),
        header(0, b"camera") + u32(3) + u32(4) + string(depth_encoding.encode()) + b"\0" +
        u32(len(depth_px) // 3) + string(depth_px),
        header(0, b"camera") + u32(3) + u32(4) + string(b"rgb8") + b"\0" + u32(12) +
        string(bytes(range(36))),
        header(0, b"camera") + u32(3) + u32(4) + string(b"plumb_bob") + u32(0) +
        struct.pack("<9d", 4, 0, 1.5, 0, 4, 1, 0, 0, 1) + struct.pack("<9d", 1, 0, 0, 0, 1, 0, 0, 0, 1) +
        struct.pack("<12d", 4, 0, 1.5, 0, 0, 4, 1, 0, 0, 0, 1, 0) + b"\0" * 25,
    ]
    connections = [record([(b"op", b"\x07"), (b"conn", u32(i)), (b"topic", t)],
                          b"".join(struct.pack("<I", len(k) + 1 + len(v)) + k + b"=" + v
                                   for k, v in [(b"topic", t), (b"type", ty), (b"md5sum", md5),
                                                (b"message_definition", b"")]))
                   for i, (t, ty, md5) in enumerate(types)]
    chunk, offsets = b"", []
    for i, m in enumerate(messages):
        chunk += connections[i]
        offsets.append(len(chunk))
        chunk += record([(b"op", b"\x02"), (b"conn", u32(i)), (b"time", time)], m)
    stored = bz2.compress(chunk, 9) if compression == "bz2" else chunk
    body = record([(b"op", b"\x05"), (b"compression", compression.encode()), (b"size", u32(len(chunk)))],
                  stored)
    chunk_pos = 13 + 4096
    for i, off in enumerate(offsets):
        body += record([(b"op", b"\x04"), (b"ver", u32(1)), (b"conn", u32(i)), (b"count", u32(1))],
                       time + u32(off))
    index_pos = chunk_pos + len(body)
    body += b"".join(connections)
    body += record([(b"op", b"\x06"), (b"ver", u32(1)), (b"chunk_pos", struct.pack("<Q", chunk_pos)),
                    (b"start_time", time), (b"end_time", time), (b"count", u32(4))],
                   b"".join(u32(i) + u32(1) for i in range(4)))
    fields = [(b"op", b"\x03"), (b"index_pos", struct.pack("<Q", index_pos)), (b"conn_count", u32(4)),
              (b"chunk_count", u32(1))]
    head = b"".join(struct.pack("<I", len(k) + 1 + len(v)) + k + b"=" + v for k, v in fields)
    bag_header = record(fields, b" " * (4096 - 8 - len(head)))
    return b"#ROSBAG V2.0\n" + bag_header + body


put("rosbag", "plain.bag", rosbag("none"))
put("rosbag", "bz2.bag", rosbag("bz2"))
put("rosbag", "float_depth.bag", rosbag("none", "32FC1"))
