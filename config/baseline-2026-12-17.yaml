# The perception of `sonomap map` on the morning of 2026-12-17, before the default network became
# mosaic_r3_s4_scores with two DNN threads (docs/evaluation.md): MOSAIC re-targeted to 384x512
# (scripts/setup makes it), one DNN thread. A baseline for `sonomap bench pipeline --config` and
# `sonomap eval labels --config`.
perception:
  model: mosaic_r3_384x512_scores
  cnn_threads: 1
