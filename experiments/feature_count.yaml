# The paper's comparison (Garforth & Webb, Methods): ORB-SLAM2 and ORB-SLAM3 with 1000 against 3000 ORB features
# on the SFU Mountain forest sequence. Needs the SFU data prepared (`harness datasets list`) and the orbslam2
# image (`harness build --system orbslam2 --source ...`): each system runs on its first backend (ORB-SLAM2 in its
# container, ORB-SLAM3 locally). experiments/feature_count_synthetic.yaml is the stand-in that runs here.
name: feature_count
description: >
  ORB features per image, 1000 vs 3000, for ORB-SLAM2 and ORB-SLAM3 on SFU forest (dry). Five repeats per arm:
  SLAM is nondeterministic, so arms are compared with a Mann-Whitney U test, not single runs.
systems: [orbslam2, orbslam3]
datasets: [sfu_forest]
grid:
  n_features: [1000, 3000]
mode: cartesian
repeats: 5
timeout_s: 3600
memory_limit_mb: 8192
appearance: true
lost_below: 0.5
metrics: [tracked_fraction, correct_fraction, longest_tracked_fraction, n_losses, init_frame, ate_sim3_rmse,
          ate_coverage, scale_drift_pct_per_100m, ms_per_frame_median]
alpha: 0.05
