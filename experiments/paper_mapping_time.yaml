# The 1000-vs-3000 comparison of ORB-SLAM3 with time for its mapping thread. At the default pacing
# (idle_ratio 1: after each frame the feed waits as long again as that frame's tracking took) 3000 features on 2
# cores let tracking outrun local mapping, and ORB-SLAM3 starts a new map every few frames (docs/experiments.md,
# "What the 40 ORB-SLAM3 runs show"). Here the feed waits four times each frame's tracking time, so the
# comparison is of the features alone. The report's study section tests the arms against each other.
#
#   harness sweep experiments/paper_mapping_time.yaml -j 2 && harness report runs/sweeps/paper_mapping_time
#
# Duration: 30 runs in 37 min with -j 2 on a quiet 2-core machine, 87-206 s a run.
name: paper_mapping_time
description: >
  ORB-SLAM3 with 1000 against 3000 ORB features on the forest, the calm forest and the trail, with four times
  each frame's tracking time left to mapping, five repeats per arm.
systems: [orbslam3]
datasets: [synthetic_forest, synthetic_forest_calm, synthetic_trail]
params:
  idle_ratio: 4
grid:
  n_features: [1000, 3000]
repeats: 5
timeout_s: 900
memory_limit_mb: 4096
appearance: true
lost_below: 0.5
alpha: 0.05
study:
  compare: n_features
