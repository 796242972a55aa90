# Nightly regression suite: ORB-SLAM3 on 4 scenes (seeds 0-3) each of the synthetic forest and trail presets,
# 80-frame clips, 2 repeats a scene (16 runs); each scene is compared with its own baseline and an arm regresses
# when a strict majority of its scenes is worse (docs/experiments.md, "Verdict over scenes").
# Cost, measured on the shared 2-core machine (experiments/results/nightly/cost.md): 1.08x the CPU time of the
# suite it replaced (2 datasets x 5 repeats of 120 frames), 1.07x the frames, 1.6x the runs; 4 of its 16 runs hit
# the then 300 s timeout, two of them early, so a full night costs somewhat more. 80 frames keep the motion per
# frame of the 120-frame head of the 300-frame presets (4 m over 80 frames, 5 cm a frame).
# `harness nightly experiments/nightly.yaml --baseline main` compares every arm with the stored baseline.
name: nightly
description: Short forest clips (4 scenes each of the synthetic forest and trail, 80 frames at 320x240) with ORB-SLAM3 defaults.
systems: [orbslam3]
datasets:
  - {name: synthetic_forest, scenes: 4, synth: {frames: 80, motion: {length_m: 4.0}}}
  - {name: synthetic_trail, scenes: 4, synth: {frames: 80, motion: {length_m: 4.0}}}
params:
  n_features: 1000
repeats: 2
input:
  resize: [320, 240]
# a hung run, not a slow one: trail runs took up to 300 s of wall time on a shared 2-core machine (load about 30)
timeout_s: 600
memory_limit_mb: 2048
appearance: true
regression:
  k: 3.0
  rel_floor: 0.05
  abs_floor:
    tracked_fraction: 0.02
