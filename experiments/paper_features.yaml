# The paper's feature-count finding on its own (the 1000-vs-3000 part of paper.yaml, in minutes rather than
# hours): ORB-SLAM2 (its image, the docker backend) on the synthetic trail at 640x480 with 1000 and 3000 ORB
# features, 5 repeats per arm (10 runs). The report's study section tests the two arms against each other:
# Fisher's exact test on status ok and the Mann-Whitney U test on tracked fraction.
#
#   harness sweep experiments/paper_features.yaml && harness report runs/sweeps/paper_features
#
# Frames are fed in lockstep (the default pacing), so running two at a time (-j 2) changes the time, not the result.
name: paper_features
description: >
  ORB-SLAM2 with 1000 against 3000 ORB features per image on the synthetic forest trail, five repeats per arm:
  the paper found that ORB-SLAM2 tracked the forest only with 3000.
systems: [orbslam2]
datasets: [synthetic_trail]
grid:
  n_features: [1000, 3000]
repeats: 5
timeout_s: 900
memory_limit_mb: 4096
appearance: true
lost_below: 0.5
metrics: [tracked_fraction, correct_fraction, longest_tracked_fraction, n_losses, init_frame, ate_sim3_rmse,
          ate_coverage, ms_per_frame_median]
alpha: 0.05
study:
  compare: n_features
