"""The COLMAP CLI driver: ``python -m runners.colmap_child --colmap BIN --input DIR --out DIR --options JSON``.

Runs ``colmap feature_extractor``, ``sequential_matcher`` and ``mapper`` (CPU, calibration fixed, forward-motion
initial-pair options), converts every model to text, and writes the driver output contract for the largest model
exactly as :mod:`runners.pycolmap_child` does. A failing COLMAP step ends this process with its exit code.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from harness.formats.driver_frames import (
    DRIVER_FRAMES,
    KEYFRAMES,
    POINTS,
    DriverFramesWriter,
    FrameState,
)
from harness.formats.ply import write_ply
from harness.formats.times import read_times
from harness.formats.tum import write_tum

SUMMARY = "colmap_summary.json"


def _run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), flush=True)
    proc = subprocess.run(cmd, stdout=sys.stdout, stderr=sys.stderr)
    if proc.returncode != 0:
        print(f"colmap step failed with exit code {proc.returncode}: {' '.join(cmd[:2])}", file=sys.stderr)
        sys.exit(proc.returncode if proc.returncode > 0 else 1)


def read_images_txt(path: Path) -> dict[str, tuple[np.ndarray, int]]:
    """``images.txt`` -> {name: (world-from-camera 4x4, number of observed 3D points)}."""
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    out = {}
    for head, obs in zip(lines[0::2], lines[1::2]):
        f = head.split()
        qw, qx, qy, qz, tx, ty, tz = (float(v) for v in f[1:8])
        cam_from_world = np.eye(4)
        cam_from_world[:3, :3] = Rotation.from_quat([qx, qy, qz, qw]).as_matrix()
        cam_from_world[:3, 3] = (tx, ty, tz)
        ids = obs.split()[2::3]
        out[f[9]] = (np.linalg.inv(cam_from_world), sum(1 for i in ids if i != "-1"))
    return out


def read_points_txt(path: Path) -> tuple[np.ndarray, np.ndarray]:
    rows = [ln.split() for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    xyz = np.array([[float(v) for v in r[1:4]] for r in rows]).reshape(-1, 3)
    rgb = np.array([[int(v) for v in r[4:7]] for r in rows], dtype=np.uint8).reshape(-1, 3)
    return xyz, rgb


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--colmap", required=True)
    ap.add_argument("--input", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--options", type=Path, required=True)
    args = ap.parse_args(argv)
    opt = json.loads(args.options.read_text())
    image_dir = args.input / "images"
    names = sorted(p.name for p in image_dir.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    times = read_times(args.input / "times.txt").tolist()
    db, sparse = args.out / "colmap.db", args.out / "sparse"
    db.unlink(missing_ok=True)
    sparse.mkdir(exist_ok=True)
    c, timing = args.colmap, {}
    threads = str(opt["num_threads"])
    t0 = time.perf_counter()
    _run([c, "feature_extractor", "--database_path", str(db), "--image_path", str(image_dir),
          "--ImageReader.camera_model", opt["camera_model"],
          "--ImageReader.camera_params", ",".join(repr(float(v)) for v in opt["camera_params"]),
          "--ImageReader.single_camera", "1", "--SiftExtraction.use_gpu", "0",
          "--SiftExtraction.num_threads", threads,
          "--SiftExtraction.max_num_features", str(opt["max_features"]),
          "--SiftExtraction.max_image_size", str(opt["max_image_size"] if opt["max_image_size"] > 0 else 100000)])
    timing["extraction_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    match = [c, "sequential_matcher", "--database_path", str(db), "--SiftMatching.use_gpu", "0",
             "--SiftMatching.num_threads", threads,
             "--SequentialMatching.overlap", str(opt["overlap"]),
             "--SequentialMatching.loop_detection", str(int(opt["loop_detection"]))]
    if opt.get("vocab_tree_path"):
        match += ["--SequentialMatching.vocab_tree_path", str(opt["vocab_tree_path"])]
    _run(match)
    timing["matching_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    refine = str(int(opt["refine_intrinsics"]))
    _run([c, "mapper", "--database_path", str(db), "--image_path", str(image_dir), "--output_path", str(sparse),
          "--Mapper.init_min_tri_angle", str(opt["init_min_tri_angle"]),
          "--Mapper.init_max_forward_motion", str(opt["init_max_forward_motion"]),
          "--Mapper.ba_refine_focal_length", refine, "--Mapper.ba_refine_extra_params", refine,
          "--Mapper.ba_refine_principal_point", "0", "--Mapper.num_threads", threads])  # fmt: skip
    timing["mapping_s"] = time.perf_counter() - t0
    total_ms = sum(timing.values()) * 1000.0

    models = {}
    for model_dir in sorted(p for p in sparse.iterdir() if p.is_dir()):
        txt = args.out / f"model_txt_{model_dir.name}"
        txt.mkdir(exist_ok=True)
        _run([c, "model_converter", "--input_path", str(model_dir), "--output_path", str(txt), "--output_type", "TXT"])
        models[model_dir.name] = txt
    registered = {m: read_images_txt(p / "images.txt") for m, p in models.items()}
    best = max(registered, key=lambda m: len(registered[m])) if registered else None
    poses = registered.get(best, {}) if best is not None else {}
    if best is not None:
        xyz, rgb = read_points_txt(models[best] / "points3D.txt")
        write_ply(args.out / POINTS, xyz, rgb)
    started = False
    kf_t, kf_m = [], []
    with DriverFramesWriter(args.out / DRIVER_FRAMES) as writer:
        for index, (name, t) in enumerate(zip(names, times)):
            entry = poses.get(name)
            started |= entry is not None
            state = FrameState.ok if entry else (FrameState.lost if started else FrameState.not_initialised)
            pose = entry[0] if entry else None
            writer.write(index, t, state, 0, entry[1] if entry else 0, total_ms / len(names), pose)
            if pose is not None:
                kf_t.append(t)
                kf_m.append(pose)
    if kf_t:
        from harness.traj.trajectory import Trajectory

        write_tum(args.out / KEYFRAMES, Trajectory.from_matrices(np.array(kf_t), np.stack(kf_m)), header=False)
    sizes = sorted((len(r) for r in registered.values()), reverse=True)
    summary = {
        "n_models": len(registered),
        "model_sizes": sizes,
        "largest_model_images": sizes[0] if sizes else 0,
        "registered_fraction": (sizes[0] / len(names)) if sizes else 0.0,
        "n_points": len(xyz) if best is not None else 0,
        "timing": timing,
    }
    (args.out / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
