input:
  frames: "0:50"
  stride_px: 2
map:
  resolution_m: 0.05
  threads: 2
  extent_m: [-10, -10, -2, 10, 10, 4]
perception:
  enabled: false
  crf_mode: lab
output:
  mesh: obj
  render_frames: [0, 10]
checkpoint:
  every_frames: 25
