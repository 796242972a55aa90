# The 1000-vs-3000 comparison of ORB-SLAM3 fed in real time, with time for its mapping thread: the way this
# comparison was made before lockstep pacing became the default, kept as the realtime control of the paper study.
# Real-time playback alone (pacing: realtime, idle_ratio 0, what ORB-SLAM3's examples do) lets tracking at 3000
# features outrun local mapping on 2 cores, and ORB-SLAM3 starts a new map every few frames; here the feed also
# waits four times each frame's tracking time. At the default lockstep pacing (experiments/paper.yaml) the
# comparison is of the features alone on any machine. The report's study section tests the arms against each other.
#
#   harness sweep experiments/paper_mapping_time.yaml -j 2 && harness report runs/sweeps/paper_mapping_time
#
name: paper_mapping_time
description: >
  ORB-SLAM3 with 1000 against 3000 ORB features on the forest, the calm forest and the trail, with four times
  each frame's tracking time left to mapping, five repeats per arm.
systems: [orbslam3]
datasets: [synthetic_forest, synthetic_forest_calm, synthetic_trail]
params:
  pacing: realtime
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
