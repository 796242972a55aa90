# The paper's study as one experiment (Garforth & Webb, ICRA 2019, Methods and Results): the five monocular
# systems on the four synthetic forest sequences, ORB-SLAM2 and ORB-SLAM3 at 1000 and 3000 ORB features, the
# others at their defaults, 5 repeats per arm: 7 arms x 4 datasets x 5 repeats = 140 runs.
#
#   harness sweep experiments/paper.yaml -j 2 && harness report runs/sweeps/paper
#
# The report adds the study section (harness.experiments.study): findings against the paper's claims, out/back
# trajectories over GPS and ground truth (Fig. 2b), point clouds (Fig. 2c), scale drift with 95 % intervals, the
# 1000-vs-3000 verdicts and the appearance statistics of the presets and a real EuRoC clip (Fig. 3 and 4).
#
# pycolmap, the offline SfM reference, is left out because it does not fit in time: COLMAP took 100 s for 40
# frames at 320x240 here (docs/running.md), so a 300-frame 640x480 sequence takes at least 750 s a run and the
# 4320-frame trail hours; run it once per sequence with `harness run --system pycolmap`.
#
# Needs the orbslam2, dso, lsd_slam and svo images (`harness build --system S --source PATH`; every system runs on
# its default backend: docker for those four, local for orbslam3).
#
# Duration (docs/experiments.md, "The paper's study"): 5 h 26 min of sweep on a quiet 2-core machine for the 140
# runs, measured in four resumable pieces (2 h 7 min, 1 min, 2 h 32 min, 46 min; rerun the command and finished
# runs are skipped), then 4 min 20 s for the report. On the long trail, which plays 432 s at 10 Hz: ORB-SLAM2
# 612-1314 s a run, DSO 1025-1113 s, LSD-SLAM 560-1030 s, SVO 30 s, ORB-SLAM3 597-658 s at 1000 features and
# 1138-1246 s at 3000; 3-162 s on the 300-frame sequences. Generating synthetic_trail_long once takes 13.5 min more.
name: paper
description: >
  Garforth & Webb's comparison rerun on the synthetic forest: ORB-SLAM2, DSO, LSD-SLAM, SVO and ORB-SLAM3 on the
  long out-and-back trail (canopy GPS), the forest, the calm forest and the trail; ORB-SLAM2 and ORB-SLAM3 with
  1000 and 3000 ORB features. The paper found that only ORB-SLAM2 and DSO tracked the forest and that LSD-SLAM
  and SVO failed to start.
systems: [orbslam2, dso, lsd_slam, svo, orbslam3]
datasets: [synthetic_trail_long, synthetic_forest, synthetic_forest_calm, synthetic_trail]
system_grid:
  orbslam2:
    n_features: [1000, 3000]
  orbslam3:
    n_features: [1000, 3000]
repeats: 5
timeout_s: 1800  # the long trail plays 432 s in real time
memory_limit_mb: 6144
appearance: true
lost_below: 0.5
metrics: [tracked_fraction, correct_fraction, longest_tracked_fraction, n_losses, init_frame, ate_sim3_rmse,
          ate_coverage, scale_drift_pct_per_100m, return_outbound_scale_ratio, gps_ape_sim3_rmse, ms_per_frame_median]
alpha: 0.05
study:
  compare: n_features
  # The real EuRoC MAV sequence of the catalog (`harness dataset fetch euroc`, or prepare a local copy): skipped
  # with a note in the report until it is there.
  appearance_datasets: [synthetic_trail_long, synthetic_forest, synthetic_forest_calm, synthetic_trail, euroc]
  # The search for the lighting and wind at which 3000 features beat 1000 for ORB-SLAM3 and on the forest preset
  # (docs/experiments.md, "Failure map"): made by
  #   harness failure-map --system orbslam3 --preset forest --lighting 0,0.35,0.7 --wind 0,0.7 --repeats 5 \
  #       --frames 150 --size 320x240 --compare n_features=1000,3000 -j 2 --out runs/failure_map/orbslam3_forest
  #   harness failure-map --system orbslam2 --preset forest --lighting 0,0.7 --wind 0 --repeats 5 --frames 150 \
  #       --compare n_features=1000,3000 -j 1 --out runs/failure_map/orbslam2_forest
  # and skipped with a note in the report until they are there.
  failure_maps: [orbslam3_forest, orbslam2_forest]
