"""The pycolmap driver process: ``python -m runners.pycolmap_child --input DIR --out DIR --options JSON``.

SIFT extraction on the CPU with the calibration fixed, sequential matching (optional loop detection with a COLMAP
vocabulary tree), incremental mapping with the initial-pair options that work on forward motion; then the driver
output contract (harness/run/contract.py) for the LARGEST model: ``driver_frames.csv`` (registered frames ``ok``
with their world-from-camera pose; unregistered frames ``not_initialised`` before the first registered one, else
``lost``; ``process_ms`` is the total time amortised over the frames), ``points.ply`` with colours,
``keyframes.tum`` (the registered poses), and ``colmap_summary.json`` (models, registered counts, stage timings).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from runners._sfm_output import parse_job, write_sfm_output

SUMMARY = "colmap_summary.json"


def _world_from_cam(image: Any) -> np.ndarray:
    cam_from_world = image.cam_from_world()  # a method in pycolmap 4.x
    m = np.eye(4)
    m[:3, :4] = cam_from_world.inverse().matrix()
    return m


def _options(pycolmap: Any, opt: dict) -> tuple[Any, ...]:
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.sift.max_num_features = int(opt["max_features"])
    extraction.max_image_size = int(opt["max_image_size"])
    extraction.num_threads = int(opt["num_threads"])
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = opt["camera_model"]
    reader.camera_params = ",".join(repr(float(v)) for v in opt["camera_params"])
    pairing = pycolmap.SequentialPairingOptions()
    pairing.overlap = int(opt["overlap"])
    pairing.loop_detection = bool(opt["loop_detection"])
    if opt.get("vocab_tree_path"):
        pairing.vocab_tree_path = str(opt["vocab_tree_path"])
    pipeline = pycolmap.IncrementalPipelineOptions()
    pipeline.mapper.init_min_tri_angle = float(opt["init_min_tri_angle"])
    pipeline.mapper.init_max_forward_motion = float(opt["init_max_forward_motion"])
    pipeline.ba_refine_focal_length = bool(opt["refine_intrinsics"])
    pipeline.ba_refine_principal_point = False
    pipeline.ba_refine_extra_params = bool(opt["refine_intrinsics"])
    pipeline.num_threads = int(opt["num_threads"])
    pipeline.random_seed = int(opt["random_seed"])
    pipeline.multiple_models = True
    return extraction, reader, pairing, pipeline


def reconstruct(pycolmap: Any, opt: dict, image_dir: Path, names: list[str], db: Path, sparse: Path
                ) -> tuple[dict, dict[str, float]]:
    """Extraction, sequential matching and incremental mapping into ``sparse``: (models by id, stage seconds)."""
    extraction, reader, pairing, pipeline = _options(pycolmap, opt)
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    pycolmap.extract_features(
        db, image_dir, image_names=names, camera_mode=pycolmap.CameraMode.SINGLE, reader_options=reader,
        extraction_options=extraction, device=pycolmap.Device.cpu,
    )  # fmt: skip
    timing["extraction_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    pycolmap.match_sequential(db, pairing_options=pairing, device=pycolmap.Device.cpu)
    timing["matching_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    models = pycolmap.incremental_mapping(db, image_dir, sparse, options=pipeline)
    timing["mapping_s"] = time.perf_counter() - t0
    return models, timing


def main(argv: list[str] | None = None) -> int:
    try:
        job, _ = parse_job(__doc__, argv)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 3
    import pycolmap

    models, timing = reconstruct(pycolmap, job.options, job.image_dir, job.names, job.db, job.sparse)
    sizes = {int(i): rec.num_reg_images() for i, rec in models.items()}
    best = max(sizes, key=lambda i: sizes[i]) if sizes else None
    poses: dict[str, np.ndarray] = {}
    n_obs: dict[str, int] = {}
    in_other: set[str] = set()
    points = None
    if best is not None:
        rec = models[best]
        for image in rec.images.values():
            if image.has_pose:
                poses[image.name] = _world_from_cam(image)
                n_obs[image.name] = int(image.num_points3D)
        for i, other in models.items():
            if int(i) != best:
                in_other |= {im.name for im in other.images.values() if im.has_pose}
        points = (np.array([p.xyz for p in rec.points3D.values()], dtype=np.float64).reshape(-1, 3),
                  np.array([p.color for p in rec.points3D.values()], dtype=np.uint8).reshape(-1, 3))  # fmt: skip
    write_sfm_output(job.out, job.names, job.times, poses, n_obs, sum(timing.values()) * 1000.0, points)
    summary = {
        "n_models": len(models),
        "model_sizes": sorted(sizes.values(), reverse=True),
        "largest_model_images": sizes.get(best, 0) if best is not None else 0,
        "registered_fraction": (sizes.get(best, 0) / len(job.names)) if best is not None else 0.0,
        "registered_in_other_models": len(in_other - set(poses)),
        "n_points": int(models[best].num_points3D()) if best is not None else 0,
        "timing": timing,
    }
    (job.out / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
