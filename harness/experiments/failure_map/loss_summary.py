"""What the per-arm loss models say together: a ranking statement is made only where it holds for every arm.

Input: the failure map's loss models, arm label ->
:meth:`harness.experiments.failure_map.loss_model.LossModel.to_dict` (or ``{"error": ...}`` for an arm without a
model). :func:`across_arms` returns sentences, each true of the arms it
names:

- which statistic ranks first: "in every arm" only when it is first in each arm's fit; otherwise per arm;
- how stable that is: the share of cluster-bootstrap resamples (over runs) in which it ranks first, per arm; a
  first place held in less than :data:`STABLE_SHARE` of the resamples is called unstable;
- which statistics' intervals exclude 0 (and with which sign) in every arm, and which only in some;
- which predictors are collinear (flagged by VIF or a correlated pair) in which arms, whose separate coefficients
  and mutual order are then not identified.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from harness.numbers import number

#: A statistic that ranks first in at least this share of the bootstrap resamples is a stable first.
STABLE_SHARE = 0.5


def fitted(models: Mapping[str, Mapping[str, Any]]) -> dict[str, Mapping[str, Any]]:
    """The arms that have a model (not an ``error``)."""
    return {arm: m for arm, m in models.items() if "effects" in m}


def _first(model: Mapping[str, Any]) -> Mapping[str, Any]:
    return min(model["effects"], key=lambda e: e["rank"])


def _share(effect: Mapping[str, Any]) -> str:
    share = effect.get("first_share")
    return "n/a" if share is None or not math.isfinite(share) else f"{100 * share:.0f} %"


def _num(value: Any) -> str:
    """A VIF or condition number: JSON wrote an infinite one (a singular design) as null."""
    return number(None if value is None else float(value), 1, missing="inf", fixed=True)


def _arms(names: Sequence[str]) -> str:
    return ", ".join(names)


def ranking_statements(models: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The sentences about the first-ranked statistic and its stability (see the module docstring)."""
    arms = fitted(models)
    if not arms:
        return ["No arm has a loss model: nothing is ranked."]
    missing = [a for a in models if a not in arms]
    firsts = {arm: _first(m) for arm, m in arms.items()}
    names = {e["statistic"] for e in firsts.values()}
    out = []
    stability = "; ".join(f"{arm}: {_share(e)}" for arm, e in firsts.items())
    if len(names) == 1:
        (name,) = names
        every = "every arm with a model" if missing else "every arm"
        out.append(f"{name} ranks first in {every} ({_arms(list(arms))}); share of bootstrap resamples in which it "
                   f"ranks first: {stability}.")  # fmt: skip
    else:
        per_arm = "; ".join(f"{e['statistic']} for {arm}" for arm, e in firsts.items())
        out.append(f"No statistic ranks first in every arm: {per_arm} (share of bootstrap resamples in which it "
                   f"ranks first: {stability}).")  # fmt: skip
    unstable = [arm for arm, e in firsts.items() if not (e.get("first_share") or 0.0) >= STABLE_SHARE]
    if unstable:
        out.append(f"The first place is unstable (held in under {100 * STABLE_SHARE:.0f} % of the resamples) for "
                   f"{_arms(unstable)}: read its ranking as undecided there.")  # fmt: skip
    if missing:
        out.append(f"No model for {_arms(missing)} (too few losses or runs): no statement covers it.")
    return out


def effect_statements(models: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Which statistics' 95 % intervals exclude 0 in every arm (with the sign) and which only in some."""
    arms = fitted(models)
    if not arms:
        return []
    stats: dict[str, dict[str, str]] = {}
    for arm, m in arms.items():
        for e in m["effects"]:
            sign = ("raises" if e["coef"] > 0 else "lowers") if e["excludes_zero"] else ""
            stats.setdefault(e["statistic"], {})[arm] = sign
    out = []
    for name, by_arm in stats.items():
        signs = {s for s in by_arm.values() if s}
        where = [arm for arm, s in by_arm.items() if s]
        if not where:
            continue
        if len(where) == len(arms) and len(signs) == 1:
            out.append(f"{name} {signs.pop()} the risk of a loss, its interval excluding 0, in every arm.")
        else:
            parts = "; ".join(f"{by_arm[arm]} it for {arm}" for arm in where)
            rest = [arm for arm in arms if arm not in where]
            tail = f"; its interval includes 0 for {_arms(rest)}" if rest else " (with opposite signs)"
            out.append(f"{name}: the interval excludes 0 only in some arms ({parts}){tail}.")
    return out


def collinearity_statements(models: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Which predictors are flagged as collinear, and where."""
    arms = fitted(models)
    out = []
    for arm, m in arms.items():
        flagged = m.get("collinear") or []
        pairs = m.get("correlated_pairs") or []
        if not flagged:
            continue
        vifs = {e["statistic"]: e.get("vif") for e in m["effects"]}
        shown = ", ".join(f"{f} (VIF {_num(vifs.get(f))})" for f in flagged)
        pair_text = "; ".join(f"{a} ~ {b} r = {r:+.2f}" for a, b, r in pairs)
        out.append(f"{arm}: collinear predictors {shown}" + (f"; correlated pairs {pair_text}" if pair_text else "")
                   + f"; condition number {_num(m.get('condition_number'))}. Their separate coefficients and "
                   "their order against each other are not identified: read them as one.")  # fmt: skip
    if arms and not out:
        out.append("No predictor is flagged as collinear in any arm.")
    return out


def across_arms(models: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Every statement about the arms' loss models together, ranking first."""
    return ranking_statements(models) + effect_statements(models) + collinearity_statements(models)
