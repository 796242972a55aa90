# The paper's study as one experiment (Garforth & Webb, ICRA 2019, Methods and Results), at the default lockstep
# pacing: ORB-SLAM2 at 1000 and 3000 ORB features, DSO, LSD-SLAM and SVO at their defaults, and ORB-SLAM3 (later
# than the paper) at its default, on three synthetic scene families that stand for the paper's data: the forest
# trail (SFU Forest), the forest flight (the Hillwood UAV videos) and the calm forest (the Unreal forest).
#
#   harness dataset prepare euroc --from PATH/TO/V1_01_easy --link     # optional: real classic sequences
#   harness sweep experiments/paper.yaml -j 2 -o runs/sweeps/paper
#   harness report runs/sweeps/paper -o experiments/results/paper
#
# What the study's results are, the wall time it took on 2 cores and what every number in the docs is read from:
# experiments/results/paper/ (study.json, verdicts.csv, findings.md, runs.csv and the study's figures) and
# docs/experiments.md, "The paper's study". The out-and-back of the paper's Fig. 2b is its own experiment,
# experiments/paper_return.yaml.
#
# The replicate is a scene. Each family is one preset (the same statistics of trees, light, wind and motion) with
# a different world and trajectory per seed, generated once; every arm runs on every scene, and arms are compared
# paired by scene (exact sign and Wilcoxon signed-rank tests, exact McNemar on ok / not ok, Holm over each family).
# Ten scenes give a smallest two-sided p of 2/1024 = 0.002 for a paired test, so a difference every scene shows
# survives Holm over a family of 20 tests. The first scene of the trail and the flight also runs 3 times: those
# reruns measure each system's own nondeterminism (its spread within a scene), never the replicates of a test.
#
# Clip lengths follow from lockstep: each frame waits for the system's mapping, so a run costs what the system's
# processing costs. ORB-SLAM2 at 3000 features maps about every frame at about 1.2 s of CPU a frame at 640x480 on
# the trail; 100 frames (6.7 s at 15 Hz, 5 m at the catalog's 5 cm a frame) of 30 scenes keep the whole study near
# 1.5 hours on 2 cores while leaving every system time to initialise (the slowest, ORB-SLAM3, within about 60
# frames). The claims about minutes of tracking cannot be judged on such clips, and the study says so.
#
# pycolmap, the offline SfM reference, is left out because it does not fit in time (COLMAP took 100 s for 40
# frames at 320x240 here, docs/running.md); run it once per sequence with `harness run --system pycolmap`.
#
# Needs the orbslam2, dso, lsd_slam and svo images (`harness build --system S --source PATH`); every system runs on
# its default backend: docker for those four, local for orbslam3.
name: paper
description: >
  Garforth & Webb's comparison rerun on synthetic forest scenes at lockstep pacing: ORB-SLAM2 (1000 and 3000 ORB
  features), DSO, LSD-SLAM, SVO and ORB-SLAM3 on ten forest trails, ten forest flights and ten calm forests, one
  world and path per scene, compared paired by scene. The paper found that only ORB-SLAM2 with 3000 features and
  DSO tracked the forest and that LSD-SLAM and SVO failed to start.
systems: [orbslam2, dso, orbslam3, lsd_slam, svo]
datasets:
  - {name: synthetic_trail, scenes: 10, repeat_scenes: 1, synth: {frames: 100, motion: {length_m: 5.0}}}
  - {name: synthetic_forest, scenes: 10, repeat_scenes: 1, synth: {frames: 100, motion: {length_m: 5.0}}}
  - {name: synthetic_forest_calm, scenes: 10, repeat_scenes: 0, synth: {frames: 100, motion: {length_m: 5.0}}}
system_grid:
  orbslam2:
    n_features: [1000, 3000]
repeats: 3
timeout_s: 1800
memory_limit_mb: 6144
appearance: true
lost_below: 0.5
metrics: [tracked_fraction, correct_fraction, longest_tracked_fraction, n_losses, init_frame, ate_sim3_rmse,
          ate_coverage, ms_per_frame_median, cpu_s]
alpha: 0.05
study:
  compare: n_features
  # The classic (structured) reference of the appearance orderings (Fig. 3 and 4): the synthetic street, on the
  # trail's camera and speed, and the real classic sequences of the catalog (KITTI, TUM monoVO, TUM RGB-D, the
  # EuRoC MAV sequence: `harness dataset fetch euroc`, or prepare a local copy) whenever they are prepared; one
  # that is not there, or whose camera barely moves (median step under a quarter of the forests'), is skipped with
  # a note in the report.
  appearance_datasets: [synthetic_trail_return, synthetic_forest, synthetic_forest_calm, synthetic_trail,
                        synthetic_street, kitti, tum_mono_indoor, tum_mono_outdoor, tum_rgbd_fr1_xyz, euroc]
  # The paper's claims, in its words (Results, Fig. 2): what each system's runs are judged against.
  names: {orbslam2: ORB-SLAM2, orbslam3: ORB-SLAM3, dso: DSO, lsd_slam: LSD-SLAM, svo: SVO}
  # The paper's dataset each synthetic preset stands for: the SFU Forest ground robot on a dirt path (the trails),
  # the Hillwood UAV flights (the forest), the Unreal game-engine forest (the calm forest).
  analogues: {trail: SFU Forest, trail_long: SFU Forest, forest: Hillwood UAV, forest_calm: Unreal}
  # The first claim that matches an arm is its claim; one without an outcome says why the paper says nothing.
  claims:
    # Each claim is judged over the scenes of a family (test ok_rate: the exact 95 % Clopper-Pearson interval of
    # the share of scenes with the claimed outcome against one half); contradicted_by says what would contradict
    # it; window_s: a claim about a duration, not testable on clips shorter than it.
    - system: orbslam3
      outcome: null
      quote: not in the paper (2019)
    - system: [lsd_slam, svo]
      analogue: Unreal
      outcome: null
      quote: not reported on Unreal
    - system: [lsd_slam, svo]
      outcome: fails
      quote: LSD-SLAM and SVO fail to start tracking on any of the forest videos
      contradicted_by: ok (tracked to the end) on more than half of the scenes
    - system: [orbslam2, dso]
      analogue: Unreal
      outcome: tracks
      quote: ORBSLAM2 and DSO also did not appear to find tracking difficult on Unreal data
      contradicted_by: ok on fewer than half of the calm scenes
    - system: orbslam2
      params: {n_features: {below: 3000}}
      outcome: fails
      quote: the two systems that were able to maintain tracking only did so ... if we substantially increased the
        number of features extracted per image (on ORBSLAM2 we use 3000 vs. the default 1000)
      contradicted_by: ORB-SLAM2 at 1000 features ok on more than half of the scenes
    - system: [orbslam2, dso]
      analogue: SFU Forest
      outcome: tracks
      quote: full sequences were obtained using either ORBSLAM2 [at 3000 features] or DSO on the SFU "dry" video
      contradicted_by: ok (the full sequence) on fewer than half of the trail scenes
    - system: [orbslam2, dso]
      analogue: Hillwood UAV
      outcome: partial
      quote: on Hillwood data, ORBSLAM2 and DSO achieved tracking for a small portion of the video (less than 1
        minute)
      contradicted_by: tracking the whole of a clip longer than a minute, or never starting, on most scenes
      window_s: 60
  # Fig. 2b's return leg is judged by experiments/paper_return.yaml (its study.return_leg): no scene here goes out
  # and back.
  # Test output: the closure messages of each system's own source in its runs' output. A system without loop
  # closure (DSO, a visual odometry) cannot contradict it: not testable here.
  loop_closure:
    systems: [orbslam2, dso]
    quote: neither system manages to recognise previously visited locations and correct the drift
    test: output
    contradicted_by: a loop-closure message in the output of a run that tracked past the turn
  # Test paired: per scene the log ratio of points per metre of tracked path, Wilcoxon over the scenes.
  density:
    denser: dso
    than: orbslam2
    quote: DSO's denser map recovers notably more structure
    contradicted_by: ORB-SLAM2's map as dense or denser, significantly over scenes
    needs: [ground_truth]
  # Test paired: per scene the fraction of the aligned map on the ground, Wilcoxon against one half.
  ground:
    systems: [orbslam2]
    quote: "ORB-SLAM2's points (Fig. 2b): the ground here is providing the majority of the tracked features"
    test: paired
    contradicted_by: less than half of the map on the ground, significantly over scenes
    needs: [ground_truth]
  # Sec. III-C: "a sparse feature-based method, ... both direct methods and ... semi-direct, using direct methods
  # for tracking and then using features later in its pipeline"; ORB-SLAM3 (later) is feature-based too.
  # Test equivalence: "no specific advantage" agrees only when the paired intervals (ok rate, tracked fraction)
  # lie inside +-margin, never from a p above alpha.
  families:
    systems: {orbslam2: feature-based, orbslam3: feature-based, dso: direct, lsd_slam: direct, svo: semi-direct}
    pair: [{system: orbslam2, params: {n_features: 3000}}, {system: dso}]
    quote: no specific advantage in this environment for feature-based (ORBSLAM2) vs. direct (DSO) methods
    contradicted_by: a difference of ok rate or tracked fraction beyond the margin, significant over scenes
    margin: 0.2
