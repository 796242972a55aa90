# The paper's Fig. 2b measured: the return/outbound scale ratio and the scale drift per 100 m of ORB-SLAM2 at 3000
# features, DSO and ORB-SLAM3 on an out-and-back trail long enough for drift to show, 100 m each way.
#
#   harness sweep experiments/paper_return.yaml -j 1 -o runs/sweeps/paper_return
#   harness report runs/sweeps/paper_return -o experiments/results/paper_return
#
# The long trail's walk, light and canopy GNSS (preset trail_long: camera at 1.4 m, 5 m correlated GPS error,
# multipath jumps about once a minute, outages), 100 m out, a tight U-turn and 100 m back, 1000 frames at 10 Hz:
# 2 m/s, 20 cm a frame. The frame step is the budget's choice: at lockstep ORB-SLAM2 at 3000 features costs about
# 1.2 s of CPU a frame here, so one scene costs it about 20 minutes of CPU, ten times what DSO or ORB-SLAM3 take for
# one scene; the catalog's 14 cm a frame (1.4 m/s at 10 Hz) would cost 1400 frames a scene. DSO and ORB-SLAM3 run
# on three scenes and ORB-SLAM2 on the first (system_scenes), which is what fitted beside the study on 2 cores.
# Each scene is its own world and path (seeds 0-2). The ratio and the drift are measured against ground truth (the
# turn found in ground truth) and against the canopy GPS, each with its interval (docs/experiments.md).
name: paper_return
description: >
  The out-and-back of the paper's Fig. 2b at a length where drift shows: 100 m each way on three synthetic forest
  trails under canopy GPS; ORB-SLAM2 at 3000 features, DSO and ORB-SLAM3, one run a scene at lockstep pacing.
systems: [dso, orbslam3, orbslam2]
system_scenes: {orbslam2: 1}
datasets:
  - {name: synthetic_trail_long, scenes: 3, synth: {frames: 1000, fps: 10.0, motion: {length_m: 100.0}}}
system_grid:
  orbslam2:
    n_features: [3000]
repeats: 1
timeout_s: 5400
memory_limit_mb: 8192
appearance: false
lost_below: 0.5
metrics: [tracked_fraction, correct_fraction, ate_sim3_rmse, ate_coverage, scale_drift_pct_per_100m,
          return_outbound_scale_ratio, gps_ape_sim3_rmse, cpu_s]
alpha: 0.05
study:
  compare: null
  names: {orbslam2: ORB-SLAM2, orbslam3: ORB-SLAM3, dso: DSO}
  analogues: {trail_long: SFU Forest}
  # Fig. 2b: "suffer scale drift on the return route, which for ORBSLAM2 appears shorter and for DSO stacks frames
  # together"; the ratio (return leg's length over the outbound's, each against the reference) below which the
  # words hold.
  return_leg:
    - system: orbslam2
      ratio_below: 0.9
      reading: 10 % shorter, visible in a top-down plot
      quote: the return route appears shorter
      contradicted_by: a return/outbound scale ratio whose interval lies at or above 0.9
    - system: dso
      ratio_below: 0.5
      reading: the return folded onto half its length or less
      quote: the return route stacks frames together
      contradicted_by: a return/outbound scale ratio whose interval lies at or above 0.5
