# sonomap map --config config/example.yaml <dataset> -o <dir>
# Every key with its default. Flags given on the command line override the file.
# Keys are checked: an unknown key, a wrong type or an out-of-range value is an error
# naming the line. Written by `sonomap config`; docs/config.md has the tables.

input:
  # Frames A:B to map, A inclusive, B exclusive; either side may be empty
  frames: ":"
  # Keep every K-th pixel in x and y; >= 1
  stride_px: 1
  # Depth below this is dropped (m); >= 0
  min_depth_m: 0.1
  # Depth above this is dropped (m); must exceed min_depth_m; > 0
  max_depth_m: 4
  # ROS bag: topic of the depth images (sensor_msgs/Image, 16UC1 in mm or 32FC1 in m)
  bag_depth_topic: "/camera/depth/image"
  # ROS bag: topic of the color images (rgb8, bgr8, rgba8, bgra8 or mono8)
  bag_color_topic: "/camera/rgb/image_color"
  # ROS bag: topic of the depth images' sensor_msgs/CameraInfo (their K)
  bag_camera_info_topic: "/camera/rgb/camera_info"
  # ROS bag: TF frame of the poses; empty: the root of the sensor frame's TF tree
  bag_world_frame: ""
  # ROS bag: TF frame of the depth images; empty: their header.frame_id
  bag_sensor_frame: ""

map:
  # Voxel edge length (m); in [0.001, 10]
  resolution_m: 0.05
  # Rays longer than this only clear space (m); <= 0: off
  max_range_m: -1
  # Ray-casting threads; in [1, 256]
  threads: 2
  # Free-space rays: octant (per endpoint voxel, the first ray into each of its 8 octants), exact
  # (every point's ray: OctoMap's result voxel for voxel; slowest) or voxel (one ray per endpoint
  # voxel to its centre: OctoMap's discretize mode; fastest). `exact_rays: true` in older configs
  # reads as `rays: exact`
  rays: octant
  # Stop with an error when the map grows beyond this (MiB); >= 0 (0: no limit)
  max_memory_mib: 0
  # World-frame box [min_x, min_y, min_z, max_x, max_y, max_z] (m): a point outside stops the run;
  # []: no limit
  extent_m: []

perception:
  # Segment the frames and map materials (false: geometry and color only)
  enabled: true
  # Segmentation network: a name (sonomap models list) or an .onnx/.json path; A+B averages the
  # class probabilities of two networks; empty: the default, mosaic_r3_s4_scores
  model: ""
  # OpenCV DNN threads; in [1, 256]
  cnn_threads: 2
  # Image the network segments for RGB-D frames: color (the sensor's registered color image) or
  # projection (the image rebuilt from the cloud, paper eq. 1; always used for clouds without an
  # image)
  label_source: color
  # Width of the segmented image: the labels and the CRF (px); in [16, 8192]
  image_width_px: 320
  # Height of the segmented image (px); in [16, 8192]
  image_height_px: 240
  # Ceilings and floors horizontal, walls, windows and doors vertical, from the depth normals (a
  # level camera)
  geometric_prior: true
  # How labels enter the voxel histograms: count (one vote per point) or confidence (a weight of 1 +
  # 15 x the network's confidence)
  fusion: count
  # Dense CRF after the CNN
  crf: true
  # CRF pairwise term: rgb (Kraehenbuehl & Koltun) or lab (CIELAB, Bell et al. 2015)
  crf_mode: rgb
  # Mean-field iterations of the CRF; in [0, 100]
  crf_iterations: 5
  # Potts weight of the CRF's smoothness kernel (densecrf's default: 3); in [0, 1000] (0: off)
  crf_gaussian_weight: 0
  # Potts weight of the CRF's appearance (color) kernel (densecrf's default: 10); in [0, 1000] (0:
  # off)
  crf_bilateral_weight: 0
  # Position std dev of the appearance kernel (px); in (0, 10000]
  crf_bilateral_sxy_px: 80
  # Color std dev of the appearance kernel; in (0, 1000]
  crf_bilateral_srgb: 13
  # Potts weight of the CRF's 3-D position kernel over the point behind each pixel; in [0, 1000] (0:
  # off)
  crf_position_weight: 5
  # Pixel std dev of the 3-D position kernel (px); in (0, 10000]
  crf_position_sxy_px: 20
  # 3-D std dev of the position kernel (m); in (0, 100]
  crf_position_sxyz_m: 0.1

realtime:
  # Real-time mode: the geometry of every frame at the sensor rate, keyframes segmented in a worker
  enabled: false
  # Replay rate of the dataset (Hz); in [0, 1000] (0: as fast as possible)
  sensor_rate_hz: 30
  # A keyframe at least every N frames; >= 0 (0: the pose rule only)
  keyframe_interval: 5
  # ... or when the sensor moved this far since the last keyframe (m); >= 0
  keyframe_translation_m: 0.3
  # ... or turned this much since the last keyframe (deg); >= 0
  keyframe_rotation_deg: 20
  # Frames waiting for geometry; when full, the oldest is dropped; in [1, 1024]
  queue_capacity: 4

output:
  # Write map.ply (RGB) and map_material.ply
  ply: true
  # Write map.ot and map_material.ot (OctoMap ColorOcTree)
  octomap: true
  # Surface mesh with materials: none, glb, gltf or obj
  mesh: glb
  # Write acoustics.json (areas, volume, RT60 per octave band)
  acoustics: true
  # Write map_color.png and map_material.png
  render_map: true
  # Frame indices drawn as figures (image, CNN, CRF)
  render_frames: []
  # Width of the renders (px); in [16, 8192]
  render_width_px: 1280
  # Height of the renders (px); in [16, 8192]
  render_height_px: 960
  # Azimuth of the map renders' view (deg)
  view_azimuth_deg: -60
  # Elevation of the map renders' view (deg); in [-90, 90]
  view_elevation_deg: 55

checkpoint:
  # Write checkpoint.smap every N frames (continue with sonomap map --resume); >= 0 (0: never)
  every_frames: 50
