"""How far the synthetic forest's frame-to-frame change sits from real footage, and what each effect contributes.

The paper's change statistics (reprojected MSE, luminance, contrast and KL change; :mod:`harness.appearance.measures`)
are measured on pairs of consecutive frames of a catalog sequence at its native rate, at ``n_pairs`` times spread
evenly over the sequence (after the first ``skip`` frames, as ``harness appearance run`` skips them). Every row
of :func:`ablation_variants` changes one thing: one effect of the renderer frozen or skipped (:class:`Effects`),
the camera's rotation or translation between the two frames removed, the pair taken half a frame interval apart,
the frames rendered at twice the resolution and area-averaged (what texture aliasing adds), or a fix put back. The
medians of each row, beside the unchanged sequence, are each cause's share.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np

from harness.appearance.measures import frame_features, make_sift, pair_statistics
from harness.numbers import number
from harness.synth.camera import make_camera
from harness.synth.embedded import catalog_params
from harness.synth.presets import SynthParams
from harness.synth.render import Effects, Renderer
from harness.synth.scene import build_world

#: Median reprojected MSE of real footage at its native rate (``harness appearance run --fps 0``): the bound the
#: synthetic forest is held to (within REAL_FACTOR of these).
REAL_MSE: dict[str, float] = {"park under trees (30 fps)": 0.0023, "city street (30 fps)": 0.0081}
REAL_FACTOR = 3.0
STATISTICS = ("reprojected_mse", "luminance_change", "contrast_change", "kl_divergence")
#: Median variance of the Laplacian (:func:`harness.appearance.measures.laplacian_variance`, the paper's 320x240
#: convention) of real footage: the bound the synthetic forests are held to (within LAPLACIAN_FACTOR of it).
REAL_LAPLACIAN: dict[str, float] = {"park under trees (720x480 grey, 30 fps)": 3632.0}
LAPLACIAN_FACTOR = 2.0


def real_mse_bounds() -> tuple[float, float]:
    """The range (low, high) of median reprojected MSE within REAL_FACTOR of the real figures."""
    return min(REAL_MSE.values()) / REAL_FACTOR, max(REAL_MSE.values()) * REAL_FACTOR


def real_laplacian_bounds() -> tuple[float, float]:
    """The range (low, high) of median variance of the Laplacian within LAPLACIAN_FACTOR of the real figure."""
    return min(REAL_LAPLACIAN.values()) / LAPLACIAN_FACTOR, max(REAL_LAPLACIAN.values()) * LAPLACIAN_FACTOR


@dataclass(frozen=True)
class Variant:
    """One row of the ablation: what is changed against the sequence as generated."""

    name: str
    effects: Effects = Effects()
    # "full"; "rotation only" / "translation only": the other removed within the pair; "half step": 1/(2 fps) apart
    camera: Literal["full", "rotation only", "translation only", "half step"] = "full"
    supersample: int = 1  # render at this multiple of the resolution and area-average back
    response: Literal["linear", "srgb"] | None = None  # another tone curve (CameraParams.response)
    length_m: float | None = None  # another outbound path length over the same frames (another speed)

    def params(self, base: SynthParams) -> SynthParams:
        """``base`` with this variant's camera and motion changes."""
        cam: dict[str, Any] = {}
        if self.supersample > 1:
            cam = {"width": base.camera.width * self.supersample, "height": base.camera.height * self.supersample}
        if self.response is not None:
            cam["response"] = self.response
        update: dict[str, Any] = {"camera": base.camera.model_copy(update=cam)}
        if self.length_m is not None:
            update["motion"] = base.motion.model_copy(update={"length_m": self.length_m})
        return base.model_copy(update=update)


def _pair_poses(renderer: Renderer, t0: float, t1: float, camera: str) -> tuple[np.ndarray, np.ndarray]:
    """World-from-camera poses of the two frames of a pair, with the rotation or translation between them removed."""
    a, b = renderer.world.motion.poses_world_from_cam(np.array([t0, t1]))
    if camera == "rotation only":
        b[:3, 3] = a[:3, 3]
    elif camera == "translation only":
        b[:3, :3] = a[:3, :3]
    return a, b


def _render(renderer: Renderer, index: int, time_s: float, pose: np.ndarray, supersample: int) -> np.ndarray:
    image = renderer.render(index, time_s=time_s, pose=pose).image
    if supersample > 1:
        h, w = image.shape[0] // supersample, image.shape[1] // supersample
        image = cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)
    return image


def pair_medians(params: SynthParams, variant: Variant = Variant("as generated"), n_pairs: int = 30,
                 skip: int = 30) -> dict[str, float]:
    """Median change statistics of ``n_pairs`` frame pairs of ``params`` (evenly spread after ``skip`` frames), and
    the median variance of the Laplacian (``laplacian_var``) of the pairs' frames."""
    p = variant.params(params)
    renderer = Renderer(build_world(p), make_camera(p.camera), variant.effects)
    step = 0.5 if variant.camera == "half step" else 1.0
    starts = np.linspace(min(skip, p.frames - 2), p.frames - 2, n_pairs).round()
    sift = make_sift()
    rows: dict[str, list[float]] = {k: [] for k in (*STATISTICS, "laplacian_var")}
    for i in starts.astype(int):
        times = (i / p.fps, (i + step) / p.fps)
        poses = _pair_poses(renderer, *times, variant.camera)
        f0, f1 = (frame_features(_render(renderer, int(i + k), times[k], poses[k], variant.supersample), sift)
                  for k in (0, 1))
        rows["laplacian_var"] += [f0.laplacian_var, f1.laplacian_var]
        pair = pair_statistics(f0, f1)
        for key in STATISTICS:
            value = getattr(pair, key)
            if value is not None:
                rows[key].append(float(value))
    return {k: float(np.median(v)) if v else float("nan") for k, v in rows.items()}


def camera_motion_per_frame(params: SynthParams) -> dict[str, float]:
    """Median and 90th percentile of the camera's translation (m) and rotation (deg) between consecutive frames."""
    from harness.synth.generate import ground_truth

    T = ground_truth(params).matrices()
    step = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
    rel = np.einsum("nji,njk->nik", T[:-1, :3, :3], T[1:, :3, :3])
    ang = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    return {"translation_m_median": float(np.median(step)), "translation_m_p90": float(np.percentile(step, 90)),
            "rotation_deg_median": float(np.median(ang)), "rotation_deg_p90": float(np.percentile(ang, 90))}


def ablation_variants(params: SynthParams) -> list[Variant]:
    """The rows for ``params``: as generated, one cause switched off at a time, everything still; for an sRGB camera
    also the linear response, and the flight at twice the speed (the forest as it was before both)."""
    off = Effects
    still = off(sensor_noise=False, exposure_swing=False, clouds=False, canopy_drift=False, canopy_shimmer=False,
                foliage_sway=False, leaf_flicker=False, motion_blur=False, lens_softness=False)
    out = [
        Variant("as generated"),
        Variant("sensor noise off", off(sensor_noise=False)),
        Variant("exposure swing off", off(exposure_swing=False)),
        Variant("clouds off", off(clouds=False)),
        Variant("canopy drift off (sun patches still)", off(canopy_drift=False)),
        Variant("canopy shimmer off (wind)", off(canopy_shimmer=False)),
        Variant("foliage sway off (wind)", off(foliage_sway=False)),
        Variant("leaf flicker off (wind)", off(leaf_flicker=False)),
        Variant("motion blur and lens softness off", off(motion_blur=False, lens_softness=False)),
        Variant("camera: no rotation within the pair", camera="translation only"),
        Variant("camera: no translation within the pair", camera="rotation only"),
        Variant("camera: half the step (pair 1/(2 fps) apart)", camera="half step"),
        Variant("sensor noise off, 2x supersampled (no aliasing)", off(sensor_noise=False), supersample=2),
        Variant("everything still but the camera", still),
    ]
    if params.camera.response != "linear":
        out.append(Variant("linear response instead of sRGB", response="linear"))
    if params.motion.profile == "drone":
        out.append(Variant("flight at twice the speed (10 cm a frame)", length_m=2 * params.motion.length_m))
        if params.camera.response != "linear":
            out.append(Variant("both: linear response, twice the speed", response="linear",
                               length_m=2 * params.motion.length_m))
    return out


def measure(catalog_names: Iterable[str] = ("synthetic_forest",), references: Iterable[str] = (
        "synthetic_forest_calm", "synthetic_trail"), n_pairs: int = 30,
        progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The ablation of each of ``catalog_names`` and the as-generated medians of ``references``, as one document."""
    doc: dict[str, Any] = {
        "method": f"median over {n_pairs} consecutive-frame pairs spread evenly after the first 30 frames, native "
                  "frame rate; statistics as harness.appearance (SIFT 100, RANSAC homography, 3 px)",
        "real_reprojected_mse": REAL_MSE,
        "real_factor": REAL_FACTOR,
        "sequences": {},
    }
    for name in [*catalog_names, *references]:
        params = catalog_params(name)
        variants = ablation_variants(params) if name in catalog_names else [Variant("as generated")]
        rows = []
        for v in variants:
            t0 = time.perf_counter()
            rows.append({"variant": v.name, **pair_medians(params, v, n_pairs)})
            if progress:
                progress(f"{name}: {v.name} ({time.perf_counter() - t0:.0f} s)")
        doc["sequences"][name] = {"params": params.model_dump(mode="json"),
                                  "camera_motion_per_frame": camera_motion_per_frame(params), "rows": rows}
    return doc


def write_measurement(doc: dict[str, Any], path: Path, label: str, commit: str | None = None) -> Path:
    """Store ``doc`` under ``label`` (e.g. ``before``, ``after``) in the JSON file ``path``, keeping other labels."""
    path = Path(path)
    data = json.loads(path.read_text()) if path.is_file() else {}
    data[label] = {**doc, "commit": commit} if commit else doc
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n")
    return path


def format_table(doc: dict[str, Any]) -> str:
    """The measurement as plain text rows (sequence, variant, the four medians)."""
    lines = [f"{'sequence / variant':72s} {'repr. MSE':>10s} {'lum chg':>9s} {'contr chg':>9s} {'KL':>9s}"]
    for name, seq in doc["sequences"].items():
        for row in seq["rows"]:
            label = f"{name}: {row['variant']}"
            lines.append(f"{label:72s} " + " ".join(f"{row[k]:9.5f}" for k in STATISTICS))
    return "\n".join(lines)


#: The tables' numbers: four decimals, two significant digits below 0.001 (:func:`harness.numbers.number`).
_fmt = partial(number, digits=4, fixed=True, small=(1e-3, 2), nonfinite=True)


def markdown_tables(data: dict[str, Any]) -> str:
    """The doc's tables from the results file ``data`` (labels ``before`` and ``after``): the catalog sequences
    before and after, then every variant of the forest after (and before where it was measured)."""
    before, after = data["before"]["sequences"], data["after"]["sequences"]
    lines = ["| sequence | | reprojected MSE | luminance change | contrast change | KL divergence |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {name} | real | {_fmt(mse)} | | | |" for name, mse in data["after"]["real_reprojected_mse"].items()]
    for name in after:
        for label, seqs in (("before", before), ("after", after)):
            if name in seqs:
                row = seqs[name]["rows"][0]
                lines.append(f"| `{name}` | {label} | " + " | ".join(_fmt(row[k]) for k in STATISTICS) + " |")
    lines += ["", "| `synthetic_forest`, one change at a time | reprojected MSE (before) | reprojected MSE | "
              "luminance change | contrast change | KL divergence |", "|---|---|---|---|---|---|"]
    old = {r["variant"]: r for r in before.get("synthetic_forest", {}).get("rows", [])}
    for row in after["synthetic_forest"]["rows"]:
        was = _fmt(old[row["variant"]]["reprojected_mse"]) if row["variant"] in old else "-"
        lines.append(f"| {row['variant']} | {was} | " + " | ".join(_fmt(row[k]) for k in STATISTICS) + " |")
    motion = [("before", before["synthetic_forest"]), ("after", after["synthetic_forest"])]
    lines += ["", "| `synthetic_forest` camera per frame | translation median (p90), m | rotation median (p90), deg |",
              "|---|---|---|"]
    for label, seq in motion:
        m = seq["camera_motion_per_frame"]
        lines.append(f"| {label} | {m['translation_m_median']:.3f} ({m['translation_m_p90']:.3f}) | "
                     f"{m['rotation_deg_median']:.2f} ({m['rotation_deg_p90']:.2f}) |")
    return "\n".join(lines)


__all__ = ["LAPLACIAN_FACTOR", "REAL_FACTOR", "REAL_LAPLACIAN", "REAL_MSE", "Variant", "ablation_variants",
           "camera_motion_per_frame", "format_table", "markdown_tables", "measure", "pair_medians",
           "real_laplacian_bounds", "real_mse_bounds", "write_measurement"]
