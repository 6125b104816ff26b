# sonomap map --config config/example.yaml <dataset> -o <dir>
# Every key with its default. Flags given on the command line override the file.
# Keys are checked: an unknown key, a wrong type or an out-of-range value is an error
# naming the line. See docs/config.md.

input:
  frames: ":"          # A:B, frames A (inclusive) to B (exclusive); either side may be empty
  stride_px: 1         # keep every K-th pixel in x and y
  min_depth_m: 0.1     # depth outside [min, max] is dropped
  max_depth_m: 4.0
  # A ROS bag (sonomap map recording.bag): its topics and TF frames; the defaults are TUM RGB-D's.
  bag_depth_topic: /camera/depth/image            # sensor_msgs/Image, 16UC1 (mm) or 32FC1 (m)
  bag_color_topic: /camera/rgb/image_color        # rgb8, bgr8, rgba8, bgra8, mono8
  bag_camera_info_topic: /camera/rgb/camera_info  # the K of the depth images
  bag_world_frame: ""    # TF frame of the poses; "": the root of the sensor frame's TF tree
  bag_sensor_frame: ""   # TF frame of the depth images; "": their header.frame_id

map:
  resolution_m: 0.05   # voxel edge
  max_range_m: -1      # rays longer than this only clear space; <= 0: no limit
  threads: 2           # ray-casting threads
  rays: octant         # free-space rays: octant (first ray into each octant of an endpoint voxel),
                       # exact (every point's ray, OctoMap's result voxel for voxel), voxel (one
                       # ray per endpoint voxel to its centre, OctoMap's discretize mode, fastest)
  max_memory_mib: 0    # stop with an error when the map grows beyond this; 0: no limit
  extent_m: []         # [min_x, min_y, min_z, max_x, max_y, max_z]: points outside stop the run

perception:
  enabled: true        # false: geometry and color only
  model: ""            # name (sonomap models list) or .onnx/.json path; "": mosaic_r3_s4_scores
  cnn_threads: 2       # OpenCV DNN threads
  label_source: color  # color: the sensor's registered color image (RGB-D frames);
                       # projection: the image rebuilt from the cloud (paper eq. 1); clouds
                       # without an image always use projection (docs/perception.md)
  image_width_px: 320  # size the labels (and the CRF) work at
  image_height_px: 240
  geometric_prior: true  # ceilings/floors horizontal, walls vertical (depth normals; a level
                         # camera)
  fusion: count        # voxel histograms: count (one vote per point) or confidence (weighted)
  crf: true            # dense CRF after the CNN
  crf_mode: rgb        # rgb (Kraehenbuehl & Koltun) or lab (Bell et al. 2015)
  crf_iterations: 5
  crf_gaussian_weight: 0     # smoothness kernel Potts weight (densecrf's default: 3; 0: off)
  crf_bilateral_weight: 0    # appearance (color) kernel Potts weight (densecrf's: 10; 0: off)
  crf_bilateral_sxy_px: 80   # appearance kernel position std dev, pixels
  crf_bilateral_srgb: 13     # appearance kernel color std dev
  crf_position_weight: 5     # 3-D position kernel (point behind each pixel); 0: off
  crf_position_sxy_px: 20    # its pixel std dev
  crf_position_sxyz_m: 0.1   # its 3-D std dev, metres

realtime:
  enabled: false       # true: geometry every frame, segmentation of keyframes in a worker
  sensor_rate_hz: 30   # replay rate; 0: as fast as possible
  keyframe_interval: 5          # a keyframe at least every N frames (0: pose rule only)
  keyframe_translation_m: 0.3   # ... or after the sensor moved this far
  keyframe_rotation_deg: 20     # ... or turned this much
  queue_capacity: 4    # frames waiting for geometry; when full, the oldest is dropped

output:
  ply: true            # map.ply (RGB), map_material.ply
  octomap: true        # map.ot, map_material.ot (ColorOcTree)
  mesh: glb            # surface mesh with materials: none, glb, gltf, obj
  acoustics: true      # acoustics.json (areas, volume, RT60 per band)
  render_map: true     # map_color.png, map_material.png
  render_frames: []    # frame panels (image, CNN, CRF) for these frame indices
  render_width_px: 1280
  render_height_px: 960
  view_azimuth_deg: -60
  view_elevation_deg: 55

checkpoint:
  every_frames: 50     # checkpoint.smap every N frames (resume with --resume); 0: never
