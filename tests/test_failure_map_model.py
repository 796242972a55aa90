"""The failure map's loss model made sound, on generated data where the true predictor is known: the camera's
rotation rate and speed from ground-truth poses, the collinearity check (VIF, condition number, correlated pairs),
the ranking's stability by cluster bootstrap over runs, and the statements that hold across arms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.special import expit

from harness.experiments.failure_map import loss_model as lm
from harness.experiments.failure_map.loss_summary import across_arms, ranking_statements
from harness.traj.motion import camera_motion
from harness.types.trajectory import Trajectory


def _ar1(rng: np.random.Generator, n: int, phi: float = 0.8) -> np.ndarray:
    """A standardised AR(1) series (frame-to-frame correlated, as the measured statistics are)."""
    x = np.zeros(n)
    e = rng.normal(size=n) * np.sqrt(1 - phi**2)
    x[0] = rng.normal()
    for t in range(1, n):
        x[t] = phi * x[t - 1] + e[t]
    return x


def _track(rng: np.random.Generator, driver: np.ndarray, slope: float, intercept: float = -3.0) -> np.ndarray:
    """From a tracked frame t, frame t+1 is lost with probability expit(intercept + slope * driver[t]); a lost
    frame recovers with probability 0.3."""
    tracked = np.ones(len(driver), dtype=bool)
    for t in range(1, len(driver)):
        if tracked[t - 1]:
            tracked[t] = rng.random() >= expit(intercept + slope * driver[t - 1])
        else:
            tracked[t] = rng.random() < 0.3
    return tracked


def _twin_runs(seed: int, twin_noise: float = 0.4, slope: float = 0.9, n_runs: int = 20, n: int = 250
               ) -> list[lm.RunTable]:
    """Loss driven by ``signal`` alone; ``twin`` = signal plus twin_noise x an independent AR(1) series (|r| about
    0.92 at 0.4), ``null`` independent of both."""
    rng = np.random.default_rng(seed)
    runs = []
    for r in range(n_runs):
        z = _ar1(rng, n)
        signal, twin = 5.0 + 2.0 * z, 5.0 + 2.0 * (z + twin_noise * _ar1(rng, n))
        runs.append(lm.RunTable(f"run{r}", _track(rng, 2.0 * z, slope),
                                {"signal": signal, "twin": twin, "null": _ar1(rng, n)}))  # fmt: skip
    return runs


def test_camera_motion_of_a_known_trajectory() -> None:
    """Ground truth at 10 Hz: 2 m/s along x while yawing at 30 deg/s; frames at 15 Hz inside it and two outside."""
    t_ref = np.arange(0.0, 4.01, 0.1)
    quat = Rotation.from_euler("z", 30.0 * t_ref[:, None], degrees=True).as_quat()
    reference = Trajectory(t_ref, np.column_stack([2.0 * t_ref, np.zeros_like(t_ref), np.zeros_like(t_ref)]), quat)
    frames = np.r_[np.arange(0.5, 3.5, 1 / 15), 4.5, 5.0]
    motion = camera_motion(reference, frames)
    inside = frames <= 4.0
    np.testing.assert_allclose(motion.rotation_rate_deg_s[inside], 30.0, rtol=1e-9)
    np.testing.assert_allclose(motion.speed_m_s[inside], 2.0, rtol=1e-9)
    assert np.isnan(motion.rotation_rate_deg_s[~inside]).all() and np.isnan(motion.speed_m_s[~inside]).all()
    with_motion = lm.with_motion(lm.RunTable("r", np.ones(len(frames), bool), {}, frames), reference)
    assert set(lm.MOTION_FEATURES) <= set(with_motion.stats)
    with pytest.raises(lm.ExperimentError, match="no frame time lies inside"):
        lm.with_motion(lm.RunTable("r", np.ones(3, bool), {}, np.array([10.0, 11.0, 12.0])), reference)


def test_the_true_predictor_is_found_and_its_collinear_twin_flagged() -> None:
    """Over 4 simulations: signal ranks first in the fit and in nearly every bootstrap resample, signal and twin
    are flagged (VIF above 5, their pair correlated beyond 0.8), the independent statistic is not (VIF near 1)."""
    for seed in range(4):
        model = lm.loss_model_from_runs(_twin_runs(seed), features=("twin", "signal", "null"), horizon=1, window=0,
                                        n_bootstrap=200, seed=seed)  # fmt: skip
        effects = {e.statistic: e for e in model.effects}
        assert model.ranking()[0] == "signal"
        assert effects["signal"].first_share >= 0.9 and effects["twin"].first_share <= 0.1
        assert sum(e.first_share for e in model.effects) == pytest.approx(1.0)
        assert sorted(model.collinear) == ["signal", "twin"]
        assert effects["signal"].vif > lm.VIF_FLAG and effects["twin"].vif > lm.VIF_FLAG
        assert effects["null"].vif < 1.2
        ((a, b, r),) = model.correlated_pairs
        assert {a, b} == {"signal", "twin"} and 0.85 < r < 0.97
        # VIF = 1 / (1 - r^2) for two predictors correlated with r and a third independent of both
        assert effects["twin"].vif == pytest.approx(1 / (1 - r**2), rel=0.05)
        alone = lm.loss_model_from_runs(_twin_runs(seed), features=("signal", "null"), horizon=1, window=0,
                                        n_bootstrap=0, seed=seed)  # fmt: skip
        assert alone.collinear == [] and alone.condition_number < 1.2 < model.condition_number


def test_a_near_copy_makes_the_ranking_unstable_and_the_report_says_so() -> None:
    """twin = signal + 0.05 x noise (r about 0.999): the data cannot tell them apart, so neither holds first place
    in the resamples reliably; the statements call the first place unstable and name the collinear pair."""
    model = lm.loss_model_from_runs(_twin_runs(7, twin_noise=0.05), features=("twin", "signal", "null"), horizon=1,
                                    window=0, n_bootstrap=200, seed=7)  # fmt: skip
    shares = {e.statistic: e.first_share for e in model.effects}
    assert shares["signal"] + shares["twin"] == pytest.approx(1.0) and max(shares.values()) < 0.9
    assert math.isinf(model.condition_number) or model.condition_number > 10
    text = " ".join(across_arms({"A": model.to_dict()}))
    assert "signal" in text and "twin" in text and "collinear" in text


def test_camera_rotation_rate_as_the_driver_is_found_among_appearance_statistics() -> None:
    """Runs over generated trajectories whose yaw rate wanders (AR(1), mean 20 deg/s, SD 10, at least 1) and whose loss is
    driven by it; rotation rate and speed come from the poses through camera_motion, beside an unrelated
    statistic. The rotation rate ranks first, speed and the statistic do not, and nothing is flagged."""
    rng = np.random.default_rng(21)
    runs = []
    fps, n = 15.0, 250
    for r in range(16):
        t = np.arange(n) / fps
        rate = np.maximum(20.0 + 10.0 * _ar1(rng, n), 1.0)  # deg/s, one way round
        yaw = np.cumsum(np.r_[0.0, rate[1:] / fps])
        speed = 1.0 + 0.2 * np.abs(_ar1(rng, n))
        x = np.cumsum(np.r_[0.0, speed[1:] / fps])
        reference = Trajectory(t, np.column_stack([x, np.zeros(n), np.zeros(n)]),
                               Rotation.from_euler("z", yaw[:, None], degrees=True).as_quat())  # fmt: skip
        tracked = _track(rng, (rate - 20.0) / 10.0 * 2.0, 0.9)
        table = lm.with_motion(lm.RunTable(f"run{r}", tracked, {"contrast": _ar1(rng, n)}, t), reference)
        np.testing.assert_allclose(table.stats["rotation_rate_deg_s"][1:], rate[1:], rtol=1e-6)
        runs.append(table)
    model = lm.loss_model_from_runs(runs, features=("contrast", *lm.MOTION_FEATURES), horizon=1, window=0,
                                    n_bootstrap=200)  # fmt: skip
    assert model.ranking()[0] == "rotation_rate_deg_s" and model.collinear == []
    first = next(e for e in model.effects if e.statistic == "rotation_rate_deg_s")
    assert first.excludes_zero and first.coef > 0 and first.first_share >= 0.9


def _model(first: str, share: float, excludes: dict[str, float] | None = None, **extra: object) -> dict:
    """A loss model as loss_model.json holds it: ``first`` ranked first; ``excludes``: statistic -> coefficient
    of those whose interval excludes 0."""
    excludes = excludes or {}
    names = [first] + [s for s in ("a", "b", "c") if s != first]
    effects = [{"statistic": s, "rank": k + 1, "coef": excludes.get(s, 0.1), "excludes_zero": s in excludes,
                "first_share": share if s == first else (1 - share) / 3, "vif": 1.0} for k, s in enumerate(names)]
    return {"effects": effects, **extra}


def test_statements_hold_for_every_arm_or_name_the_arms() -> None:
    same = {"A": _model("a", 0.8, {"a": 1.0}), "B": _model("a", 0.9, {"a": 0.5, "b": -0.3})}
    text = across_arms(same)
    assert text[0].startswith("a ranks first in every arm (A, B)") and "A: 80 %; B: 90 %" in text[0]
    assert "a raises the risk of a loss, its interval excluding 0, in every arm." in text
    assert any(s.startswith("b: the interval excludes 0 only in some arms (lowers it for B); its interval includes "
                            "0 for A") for s in text)  # fmt: skip
    split = {"A": _model("a", 0.8), "B": _model("b", 0.3), "C": {"error": "too few losses"}}
    text = ranking_statements(split)
    assert text[0].startswith("No statistic ranks first in every arm: a for A; b for B")
    assert any("unstable" in s and "for B" in s and "A" not in s.split("for")[-1] for s in text)
    assert any(s.startswith("No model for C") for s in text)
    flagged = {"A": _model("a", 0.6, collinear=["a", "b"], correlated_pairs=[["a", "b", 0.93]],
                           condition_number=5.2)}  # fmt: skip
    (statement,) = [s for s in across_arms(flagged) if "collinear" in s]
    assert statement.startswith("A: collinear predictors a (VIF 1.0), b (VIF 1.0); correlated pairs a ~ b r = +0.93")
    assert ranking_statements({}) == ["No arm has a loss model: nothing is ranked."]
