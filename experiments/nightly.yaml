# Nightly regression suite: short synthetic forest clips with ORB-SLAM3, 5 repeats each (10 runs, about 2 minutes on
# 2 cores). `harness nightly experiments/nightly.yaml --baseline main` compares every arm with the stored baseline.
name: nightly
description: Short forest clips (synthetic forest and trail, 120 frames at 320x240) with ORB-SLAM3 defaults.
systems: [orbslam3]
datasets: [synthetic_forest, synthetic_trail]
params:
  n_features: 1000
repeats: 5
input:
  head: 120
  resize: [320, 240]
timeout_s: 300
memory_limit_mb: 2048
appearance: true
regression:
  k: 3.0
  rel_floor: 0.05
  abs_floor:
    tracked_fraction: 0.02
