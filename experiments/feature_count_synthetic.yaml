# Stand-in for feature_count.yaml that runs on this machine: ORB-SLAM2 (in its image, the docker backend) and
# ORB-SLAM3 (pyorbslam3, local) with 1000 against 3000 ORB features on the two synthetic forest presets (150 frames
# at 320x240), 5 repeats per arm (40 runs).
name: feature_count_synthetic
description: >
  ORB features per image, 1000 vs 3000, for ORB-SLAM2 and ORB-SLAM3 on the synthetic forest and trail sequences
  (generated on first use), five repeats per arm; each system on its default backend.
systems: [orbslam2, orbslam3]
datasets: [synthetic_forest, synthetic_trail]
grid:
  n_features: [1000, 3000]
repeats: 5
input:
  head: 150
  resize: [320, 240]  # measured: at 640x480 orbslam3 lost track in all 20 runs (tracked 7-30 %)
timeout_s: 600
memory_limit_mb: 4096
appearance: true
metrics: [tracked_fraction, correct_fraction, longest_tracked_fraction, n_losses, init_frame, ate_sim3_rmse,
          ate_coverage, ms_per_frame_median]
