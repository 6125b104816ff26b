# The perception of `sonomap map` before the real-RGB-D work of 2026-12-17 (docs/evaluation.md):
# the image rebuilt from the cloud (paper eq. 1), no geometric prior, densecrf's RGB kernels.
# A baseline for `sonomap bench pipeline --config` and `sonomap eval labels --config`.
perception:
  model: mosaic_r3_384x512_scores  # the default network then (scripts/setup makes it)
  cnn_threads: 1
  label_source: projection
  geometric_prior: false
  crf: true
  crf_gaussian_weight: 3
  crf_bilateral_weight: 10
  crf_position_weight: 0
