# The README's systems table: every SLAM system once on each of the four short synthetic sequences (the forest
# flight, the trail, and the positive controls: the nadir survey and the hand-held sideways walk), 640x480,
# default parameters (ORB-SLAM2 at 1000 and 3000 features), lockstep pacing. The results the README
# quotes are the report's runs.csv, kept in experiments/results/systems_table/ (a test checks every number).
#
#   harness sweep experiments/systems_table.yaml -j 2 -o runs/sweeps/systems_table
#   harness report runs/sweeps/systems_table -o experiments/results/systems_table
name: systems_table
description: >
  Each SLAM system once on the synthetic forest flight, trail, nadir survey and sideways walk, at its default
  parameters (ORB-SLAM2 at 1000 and 3000 features) and the default lockstep pacing.
systems: [orbslam2, orbslam3, dso, lsd_slam, svo]
datasets: [synthetic_trail, synthetic_forest, synthetic_survey, synthetic_sideways]
system_grid:
  orbslam2:
    n_features: [1000, 3000]
repeats: 1
timeout_s: 1800
memory_limit_mb: 6144
appearance: false
metrics: [tracked_fraction, correct_fraction, ate_sim3_rmse, ate_coverage, n_losses, runtime_s, cpu_s]
