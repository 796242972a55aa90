"""The realism of every scene family the study runs on, over several seeds: median variance of the Laplacian and
median reprojected MSE (and the other change statistics) of each seed's scene, the median over the seeds and
their range, and whether each lies in the range its family is held to.

A family is a catalog entry with the study's overrides (:class:`Family`); its scene ``k`` is the entry with
``seed = k``, as :mod:`harness.experiments.scenes` makes them. What a family is held to:

- ``real footage`` (the forests): variance of the Laplacian within LAPLACIAN_FACTOR of real footage under trees
  (:data:`~harness.synth.realism.REAL_LAPLACIAN`), reprojected MSE within REAL_FACTOR of real video
  (:func:`~harness.synth.realism.real_mse_bounds`);
- ``the paper's Unreal forest`` (the calm forest, standing for the game-engine data): the paper's reading of it
  (Fig. 3d and 4b), not real footage: both statistics below those of every family held to real footage;
- ``structured scenes`` (the street): reprojected MSE within REAL_FACTOR of real video (a city street is one of
  the real clips), variance of the Laplacian below every forest's (Fig. 3d: structured scenes at the low end).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Literal

import numpy as np

from harness.numbers import number
from harness.synth.embedded import catalog_params
from harness.synth.presets import merge_overrides
from harness.synth.realism import (
    LAPLACIAN_FACTOR,
    REAL_FACTOR,
    REAL_LAPLACIAN,
    REAL_MSE,
    STATISTICS,
    pair_medians,
    real_laplacian_bounds,
    real_mse_bounds,
)

HeldTo = Literal["real footage", "the paper's Unreal forest", "structured scenes"]
REAL, UNREAL, STRUCTURED = "real footage", "the paper's Unreal forest", "structured scenes"
JUDGED = ("laplacian_var", "reprojected_mse")


@dataclass(frozen=True)
class Family:
    """One scene family: a catalog entry, the study's overrides of its parameters, and what it is held to."""

    catalog_name: str
    overrides: dict[str, Any] = field(default_factory=dict)
    held_to: HeldTo = "real footage"

    def params(self, seed: int) -> Any:
        """The generator parameters of scene ``seed``."""
        return catalog_params(self.catalog_name, merge_overrides(self.overrides, {"seed": seed}))


def measure_family(family: Family, seeds: Sequence[int], n_pairs: int,
                   progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The per-seed medians of ``family`` and, per statistic, the median over the seeds and their range."""
    per_seed = []
    for seed in seeds:
        row = {"seed": seed, **pair_medians(family.params(seed), n_pairs=n_pairs)}
        per_seed.append(row)
        if progress:
            progress(f"{family.catalog_name} seed {seed}: laplacian {row['laplacian_var']:.0f}, "
                     f"MSE {row['reprojected_mse']:.5f}")
    summary = {}
    for key in (*JUDGED, *STATISTICS[1:]):
        values = [r[key] for r in per_seed]
        summary[key] = {"median": float(np.median(values)), "min": float(np.min(values)),
                        "max": float(np.max(values))}
    return {"catalog_name": family.catalog_name, "overrides": family.overrides, "held_to": family.held_to,
            "params_seed0": family.params(seeds[0]).model_dump(mode="json"), "per_seed": per_seed, **summary}


def judge(families: dict[str, dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per family and judged statistic: the range it is held to (``low``, ``high``; None = open) and whether its
    median over the seeds lies within it (module docstring)."""
    real = [f for f in families.values() if f["held_to"] == REAL]
    below = {key: min((f[key]["median"] for f in real), default=float("inf")) for key in JUDGED}
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for name, fam in families.items():
        bounds: dict[str, tuple[float | None, float | None]] = {}
        if fam["held_to"] == REAL:
            bounds = {"laplacian_var": real_laplacian_bounds(), "reprojected_mse": real_mse_bounds()}
        elif fam["held_to"] == UNREAL:
            bounds = {"laplacian_var": (None, below["laplacian_var"]),
                      "reprojected_mse": (None, below["reprojected_mse"])}
        else:
            bounds = {"laplacian_var": (None, below["laplacian_var"]), "reprojected_mse": real_mse_bounds()}
        out[name] = {}
        for key, (low, high) in bounds.items():
            value = fam[key]["median"]
            ok = (low is None or value >= low) and (high is None or value <= high)
            out[name][key] = {"low": low, "high": high, "within": bool(ok)}
    return out


def measure_families(families: dict[str, Family], seeds: Iterable[int] = range(5), n_pairs: int = 30,
                     progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every family of ``families`` (label -> family) measured over ``seeds``, judged, as one document."""
    seeds = list(seeds)
    measured = {label: measure_family(f, seeds, n_pairs, progress) for label, f in families.items()}
    verdicts = judge(measured)
    for label, fam in measured.items():
        fam["judged"] = verdicts[label]
    return {
        "method": f"per seed: median over {n_pairs} consecutive-frame pairs spread evenly after the first 30 "
                  "frames, native frame rate (the variance of the Laplacian over both frames of every pair, "
                  "harness.appearance.measures.laplacian_variance at 320x240); per family: the median of the seeds' "
                  f"medians and their range, seeds {seeds[0]}-{seeds[-1]}",
        "real_laplacian_var": REAL_LAPLACIAN, "laplacian_factor": LAPLACIAN_FACTOR,
        "real_reprojected_mse": REAL_MSE, "real_factor": REAL_FACTOR, "seeds": seeds, "families": measured,
    }


def merge_family_docs(docs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One document of the families of several :func:`measure_families` documents (the same method and seeds),
    judged together."""
    if len({(d["method"], tuple(d["seeds"])) for d in docs}) != 1:
        raise ValueError("the documents were measured by different methods or seeds")
    merged = {**docs[0], "families": {k: v for d in docs for k, v in d["families"].items()}}
    verdicts = judge(merged["families"])
    for label, fam in merged["families"].items():
        fam["judged"] = verdicts[label]
    return merged


#: The table's numbers: four decimals, none from 10 up, two significant digits below 0.001
#: (:func:`harness.numbers.number`).
_fmt = partial(number, digits=4, fixed=True, small=(1e-3, 2), large=(10.0, 0), nonfinite=True)


def _bound(judged: dict[str, Any]) -> str:
    low, high = judged["low"], judged["high"]
    text = f"{_fmt(low)}-{_fmt(high)}" if low is not None else f"below {_fmt(high)}"
    return f"{text}: {'yes' if judged['within'] else 'NO'}"


def family_table(doc: dict[str, Any]) -> str:
    """The families' table (markdown) from a :func:`measure_families` document."""
    verdicts = judge(doc["families"])
    lines = [f"Measured {doc['method']}.", "",
             "| family | held to | variance of the Laplacian, median (range) | within | reprojected MSE, median "
             "(range) | within |", "|---|---|---|---|---|---|"]
    lap = ", ".join(f"{_fmt(v)} ({k})" for k, v in doc["real_laplacian_var"].items())
    mse = ", ".join(f"{_fmt(v)} ({k})" for k, v in doc["real_reprojected_mse"].items())
    lines.append(f"| real footage | | {lap} | | {mse} | |")
    for label, fam in doc["families"].items():
        cells = []
        for key in JUDGED:
            s = fam[key]
            cells += [f"{_fmt(s['median'])} ({_fmt(s['min'])}-{_fmt(s['max'])})", _bound(verdicts[label][key])]
        lines.append(f"| `{label}` | {fam['held_to']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


__all__ = ["REAL", "STRUCTURED", "UNREAL", "Family", "family_table", "judge", "measure_families",
           "merge_family_docs"]
