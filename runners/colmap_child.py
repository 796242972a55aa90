"""The COLMAP CLI driver: ``python -m runners.colmap_child --colmap BIN --input DIR --out DIR --options JSON``.

Runs ``colmap feature_extractor``, ``sequential_matcher`` and ``mapper`` (CPU, calibration fixed, forward-motion
initial-pair options), converts every model to text, and writes the driver output contract for the largest model
exactly as :mod:`runners.pycolmap_child` does. A failing COLMAP step ends this process with its exit code.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from runners._sfm_output import parse_job, write_sfm_output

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


def reconstruct(colmap: str, image_dir: Path, db: Path, sparse: Path, opt: dict) -> dict[str, float]:
    """feature_extractor, sequential_matcher and mapper into ``sparse``; the seconds each stage took."""
    threads = str(opt["num_threads"])
    timing = {}
    t0 = time.perf_counter()
    _run([colmap, "feature_extractor", "--database_path", str(db), "--image_path", str(image_dir),
          "--ImageReader.camera_model", opt["camera_model"],
          "--ImageReader.camera_params", ",".join(repr(float(v)) for v in opt["camera_params"]),
          "--ImageReader.single_camera", "1", "--SiftExtraction.use_gpu", "0",
          "--SiftExtraction.num_threads", threads,
          "--SiftExtraction.max_num_features", str(opt["max_features"]),
          "--SiftExtraction.max_image_size", str(opt["max_image_size"] if opt["max_image_size"] > 0 else 100000)])
    timing["extraction_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    match = [colmap, "sequential_matcher", "--database_path", str(db), "--SiftMatching.use_gpu", "0",
             "--SiftMatching.num_threads", threads,
             "--SequentialMatching.overlap", str(opt["overlap"]),
             "--SequentialMatching.loop_detection", str(int(opt["loop_detection"]))]
    if opt.get("vocab_tree_path"):
        match += ["--SequentialMatching.vocab_tree_path", str(opt["vocab_tree_path"])]
    _run(match)
    timing["matching_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    refine = str(int(opt["refine_intrinsics"]))
    _run([colmap, "mapper", "--database_path", str(db), "--image_path", str(image_dir), "--output_path", str(sparse),
          "--Mapper.init_min_tri_angle", str(opt["init_min_tri_angle"]),
          "--Mapper.init_max_forward_motion", str(opt["init_max_forward_motion"]),
          "--Mapper.ba_refine_focal_length", refine, "--Mapper.ba_refine_extra_params", refine,
          "--Mapper.ba_refine_principal_point", "0", "--Mapper.num_threads", threads])  # fmt: skip
    timing["mapping_s"] = time.perf_counter() - t0
    return timing


def main(argv: list[str] | None = None) -> int:
    try:
        job, args = parse_job(__doc__, argv, colmap_binary=True)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 3
    timing = reconstruct(args.colmap, job.image_dir, job.db, job.sparse, job.options)
    models = {}
    for model_dir in sorted(p for p in job.sparse.iterdir() if p.is_dir()):
        txt = job.out / f"model_txt_{model_dir.name}"
        txt.mkdir(exist_ok=True)
        _run([args.colmap, "model_converter", "--input_path", str(model_dir), "--output_path", str(txt),
              "--output_type", "TXT"])  # fmt: skip
        models[model_dir.name] = txt
    registered = {m: read_images_txt(p / "images.txt") for m, p in models.items()}
    best = max(registered, key=lambda m: len(registered[m])) if registered else None
    entries = registered.get(best, {}) if best is not None else {}
    points = read_points_txt(models[best] / "points3D.txt") if best is not None else None
    write_sfm_output(job.out, job.names, job.times, {n: e[0] for n, e in entries.items()},
                     {n: e[1] for n, e in entries.items()}, sum(timing.values()) * 1000.0, points)  # fmt: skip
    sizes = sorted((len(r) for r in registered.values()), reverse=True)
    summary = {
        "n_models": len(registered),
        "model_sizes": sizes,
        "largest_model_images": sizes[0] if sizes else 0,
        "registered_fraction": (sizes[0] / len(job.names)) if sizes else 0.0,
        "n_points": len(points[0]) if points is not None else 0,
        "timing": timing,
    }
    (job.out / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
