"""``harness eval traj`` and ``harness eval gps``: thin wrappers over :mod:`harness.traj.api`."""

from __future__ import annotations

import json
import math
from enum import Enum
from pathlib import Path
from typing import Any

import typer

from harness.cli.options import EstFormat, EstTimes, JsonContract, TOffset, TrajFormat
from harness.traj.modes import AlignMode, DeltaUnit


class _GpsFmt(str, Enum):
    csv = "csv"
    navsat = "navsat"
    nmea = "nmea"
    bag = "bag"


def _positive(value: float, option: str, allow_zero: bool = False) -> None:
    """Refuse a non-finite, negative (or, unless ``allow_zero``, zero) numeric option with a one-line ConfigError."""
    from harness.errors import ConfigError

    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise ConfigError(f"{option} {value:g} is not allowed", field=option,
                          expected="a non-negative number" if allow_zero else "a positive number")


def _stats_rows(table: Any, name: str, st: dict[str, float], unit: str) -> None:
    table.add_row(f"{name} {unit}", *(f"{st[k]:.4g}" for k in ("rmse", "mean", "median", "std", "min", "max")))


def _stats_table(title: str) -> Any:
    from rich import box
    from rich.table import Table

    t = Table(title=title, box=box.SIMPLE_HEAD)
    t.add_column("metric", no_wrap=True)
    for k in ("rmse", "mean", "median", "std", "min", "max"):
        t.add_column(k, justify="right", no_wrap=True)
    return t


def traj(
    ref: Path = typer.Argument(..., help="Reference trajectory file (world-from-camera)."),
    est: Path = typer.Argument(..., help="Estimated trajectory file."),
    ref_format: TrajFormat | None = typer.Option(None, "--ref-format", help="Reference format (default: detected)."),
    est_format: EstFormat = None,
    ref_times: Path | None = typer.Option(None, "--ref-times", help="Times file for a KITTI reference."),
    est_times: EstTimes = None,
    align: AlignMode = typer.Option(AlignMode.sim3, "--align", help="Alignment of the estimate onto the reference."),
    n_align: int | None = typer.Option(None, "--n-align", help="Align on the first N matched poses only."),
    t_max_diff: float = typer.Option(0.01, "--t-max-diff", help="Max |dt| (s) to associate two poses."),
    t_offset: TOffset = 0.0,
    delta: float = typer.Option(1.0, "--delta", help="RPE delta, in --delta-unit."),
    delta_unit: DeltaUnit = typer.Option(DeltaUnit.frames, "--delta-unit", help="RPE delta unit."),
    all_pairs: bool = typer.Option(False, "--all-pairs", help="RPE over all pairs instead of consecutive ones."),
    interpolate: bool = typer.Option(False, "--interpolate", help="Sample REF at EST's times (linear + slerp) "
                                     "instead of nearest-timestamp association (low-rate references)."),
    allow_dup: bool = typer.Option(False, "--allow-duplicate-timestamps", help="Keep repeated timestamps as evo does "
                                   "(matching picks one pose per time) instead of refusing the file."),
    kitti: bool = typer.Option(False, "--kitti", help="Also KITTI 100-800 m relative errors (with --extended)."),
    extended: bool = typer.Option(False, "--extended", help="Add rotation errors and pair counts to the JSON."),
    as_json: JsonContract = False,
) -> None:
    """APE and RPE of EST against REF, evo-identical (APE/RPE translation in metres)."""
    from rich.console import Console

    from harness.errors import ConfigError
    from harness.formats.trajectory import check_index_pairing, is_untimed, read_trajectory
    from harness.traj.api import evaluate_trajectory

    if n_align is not None and n_align < 1:
        raise ConfigError(f"--n-align {n_align} aligns on no pose", field="--n-align",
                          expected="a positive number of poses", hint="omit it to align on all matched poses")
    _positive(t_max_diff, "--t-max-diff", allow_zero=True)
    _positive(delta, "--delta")
    r = read_trajectory(ref, ref_format.value if ref_format else None, ref_times, allow_duplicates=allow_dup)
    e = read_trajectory(est, est_format.value if est_format else None, est_times, allow_duplicates=allow_dup)
    if is_untimed(ref, ref_format.value if ref_format else None, ref_times) and is_untimed(
            est, est_format.value if est_format else None, est_times):
        check_index_pairing(r, ref, e, est)
    res = evaluate_trajectory(
        r, e, align.value, t_max_diff, t_offset, delta, delta_unit.value, all_pairs,
        n_align=n_align, kitti=kitti, interpolate_ref=interpolate, ref_name=str(ref), est_name=str(est),
    )
    if as_json:
        typer.echo(json.dumps(res.to_json(extended or kitti)))
        return
    console = Console()
    console.print(f"{ref} ({res.n_ref} poses) vs {est} ({res.n_est} poses): {res.n_matched} matched "
                  f"(|dt| <= {t_max_diff} s), alignment {align.value}, scale {res.alignment.scale:.6f}")
    kind = "all" if all_pairs else "consecutive"
    pairs = f"RPE: delta {delta:g} {delta_unit.value}, {kind} pairs ({res.n_rpe_pairs})"
    tab = _stats_table(f"errors after {align.value} alignment; {pairs}")
    _stats_rows(tab, "APE", res.ape.to_dict(), "m")
    _stats_rows(tab, "APE", res.ape_rotation_deg.to_dict(), "deg")
    _stats_rows(tab, "RPE", res.rpe.to_dict(), "m")
    _stats_rows(tab, "RPE", res.rpe_rotation_deg.to_dict(), "deg")
    console.print(tab)
    if res.kitti is not None:
        console.print(f"KITTI relative errors: {res.kitti.t_err_pct_mean:.3f} % translation, "
                      f"{res.kitti.r_err_deg_per_100m_mean:.4f} deg/100 m rotation")


def gps(
    gps_file: Path = typer.Argument(..., metavar="GPS", help="GPS fixes: our CSV, navsat CSV, NMEA or a ROS bag."),
    est: Path = typer.Argument(..., help="Estimated trajectory file."),
    gps_format: _GpsFmt | None = typer.Option(None, "--gps-format", help="GPS format (default: detected)."),
    topic: str | None = typer.Option(None, "--topic", help="NavSatFix topic when the bag has several."),
    est_format: EstFormat = None,
    est_times: EstTimes = None,
    window_m: float = typer.Option(50.0, "--window-m", help="Scale window length, metres of GPS path."),
    stride_m: float | None = typer.Option(None, "--stride-m", help="Window stride in metres (default: half)."),
    horizontal: bool = typer.Option(False, "--horizontal", help="Score east/north only (ignore altitude)."),
    t_offset: TOffset = 0.0,
    max_gap_s: float = typer.Option(2.0, "--max-gap-s", help="Do not interpolate GPS across longer gaps."),
    unweighted: bool = typer.Option(False, "--unweighted", help="Ignore the fixes' reported accuracy."),
    as_json: JsonContract = False,
) -> None:
    """Global Sim(3) ATE, scale drift (joint fit, with its interval; windowed beside it) and, for an out-and-back
    track, the return/outbound scale ratio of EST against GPS fixes."""
    from rich.console import Console

    from harness.formats.gps import read_gps
    from harness.formats.trajectory import read_trajectory
    from harness.traj.api import evaluate_gps

    _positive(window_m, "--window-m")
    if stride_m is not None:
        _positive(stride_m, "--stride-m")
    _positive(max_gap_s, "--max-gap-s")

    fixes = read_gps(gps_file, gps_format.value if gps_format else None, topic=topic)
    e = read_trajectory(est, est_format.value if est_format else None, est_times)
    res = evaluate_gps(fixes, e, window_m, horizontal, stride_m=stride_m, t_offset=t_offset, max_gap_s=max_gap_s,
                       weighted=not unweighted, gps_name=str(gps_file), est_name=str(est))
    out = res.to_json()
    if as_json:
        typer.echo(json.dumps(out))
        return
    console = Console()
    console.print(f"{gps_file}: {res.n_fixes} fixes ({res.n_rejected} rejected); {est}: {res.n_matched} poses "
                  f"matched; {'horizontal' if horizontal else '3-D'} Sim(3) scale {res.alignment.scale:.6f}")
    tab = _stats_table("error against GPS")
    _stats_rows(tab, "APE", out["ape_sim3"], "m")
    console.print(tab)
    floor = res.gps_error_floor_m
    floor_text = "unknown" if floor is None else f"{floor:.3f} m"
    console.print(f"GPS error floor (RMS of reported 1-sigma accuracy): {floor_text}")
    _print_windowed(console, res, window_m, stride_m)
    j = res.joint
    if j is not None and j.drift is None:
        console.print(f"scale drift n/a: {j.drift_reason()}", highlight=False)
    if j is not None and j.drift is not None:
        lo, hi = j.drift.ci95_pct_per_100m
        console.print(f"scale drift {j.drift.drift_pct_per_100m:+.3f} %/100 m (joint fit of {j.drift.n_fixes} fixes, "
                      f"95 % CI {lo:+.3f}..{hi:+.3f}, {j.drift.n_effective:.0f} effective fixes)")
    if j is not None and j.legs is not None and j.turn is not None:
        lo, hi = j.legs.ci95
        console.print(f"return/outbound scale ratio {j.legs.ratio:.4f} (95 % CI {lo:.4f}..{hi:.4f}; turn at "
                      f"{j.turn.path_distance_m:.0f} m of {j.turn.path_length_m:.0f} m of GPS path)")
    for n in () if j is None else j.notes:
        console.print(f"note: {n}")


def _print_windowed(console: Any, res: Any, window_m: float, stride_m: float | None) -> None:
    """The per-window scales and the windowed drift of a GpsEvaluation, or ``n/a: REASON`` (the reason its JSON
    gives) with what to change in the command that was run."""
    from rich.table import Table

    d = res.drift
    if d is not None:
        wt = Table(title=f"scale per {d.window_m:g} m window (stride {d.stride_m:g} m)")
        for c in ("start m", "poses", "scale"):
            wt.add_column(c, justify="right")
        for s0, n, sc in zip(d.window_start_m, d.n_poses, d.scale):
            wt.add_row(f"{s0:.1f}", str(int(n)), f"{sc:.5f}" if math.isfinite(sc) else "-")
        console.print(wt)
    reason = res.windowed_reason()
    if reason is None:
        console.print(f"windowed scale drift {d.drift_pct_per_100m:+.3f} %/100 m (Theil-Sen 95 % CI "
                      f"{d.drift_pct_per_100m_low:+.3f}..{d.drift_pct_per_100m_high:+.3f}), last/first window "
                      f"{d.ratio_last_first:.4f}")
        return
    if d is None and res.note_field == "window_m":
        hint = f"; pass a smaller --window-m (now {window_m:g})"
    elif d is None and res.note_field == "stride_m":
        hint = f"; pass a larger --stride-m (now {window_m / 2 if stride_m is None else stride_m:g})"
    elif d is not None:
        hint = (f"; pass a smaller --stride-m (now {d.stride_m:g})" if stride_m is not None and stride_m > window_m / 2
                else f"; pass a smaller --window-m (now {window_m:g}) for more windows")
    else:
        hint = ""
    console.print(f"windowed scale drift n/a: {reason}{hint}", highlight=False)


def register(app: typer.Typer) -> None:
    """Add the ``eval`` sub-app (traj, gps) to the root app."""
    sub = typer.Typer(help="Score trajectories: APE/RPE against ground truth, scale drift against GPS.",
                      no_args_is_help=True)
    sub.command("traj")(traj)
    sub.command("gps")(gps)
    app.add_typer(sub, name="eval")
