# The sweep the report folder's size and writing time are measured on (docs/experiments.md, "Reports"): ORB-SLAM3
# (pyorbslam3, local) at 1000 and 3000 ORB features on the two synthetic forest presets, 150 frames at 320x240,
# 3 repeats per arm (12 runs), each with its Rerun recording.
name: report_size
description: >
  ORB-SLAM3 at 1000 and 3000 features on the synthetic forest and trail (150 frames at 320x240), three repeats per
  arm with Rerun recordings: the sweep the report folder's size and writing time are measured on.
systems: [orbslam3]
datasets: [synthetic_forest, synthetic_trail]
grid:
  n_features: [1000, 3000]
repeats: 3
input:
  head: 150
  resize: [320, 240]
timeout_s: 600
memory_limit_mb: 4096
appearance: true
rerun: true
