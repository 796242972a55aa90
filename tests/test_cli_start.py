"""The CLI starts fast: `harness --version` and `harness --help` in at most 0.25 s, because importing the CLI loads
neither the generator, the datasets, the numerical stack nor pydantic (each command imports what it needs)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Modules a command may need but the CLI's start must not import.
HEAVY = ("numpy", "scipy", "cv2", "pydantic", "yaml", "matplotlib", "harness.synth.presets", "harness.synth.embedded",
         "harness.datasets", "harness.experiments", "harness.run", "harness.traj.trajectory", "harness.vocab")
START_BUDGET_S = 0.25


def _python(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, cwd=REPO, timeout=60)


def test_importing_the_cli_loads_no_heavy_module() -> None:
    code = ("import sys, harness.cli.main; "
            f"print(' '.join(m for m in {HEAVY!r} if any(k == m or k.startswith(m + '.') for k in sys.modules)))")
    result = _python("-c", code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == []


@pytest.mark.parametrize("flag", ["--version", "--help"])
def test_version_and_help_start_within_budget(flag: str) -> None:
    """Whole process (interpreter, imports, output): its CPU time (user + system, which a busy machine does not
    change) and the best wall time of up to ten runs (three when one is within budget), unless every core is busy
    (the load average at least the cores: the wait for a core is then the machine's, and the test says so)."""
    walls, cpus = [], []
    for _ in range(10):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        result = _python("-m", "harness", flag)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        assert result.returncode == 0, result.stderr
        if len(walls) >= 3 and min(walls) <= START_BUDGET_S:
            break
    assert min(cpus) <= START_BUDGET_S, f"harness {flag}: {min(cpus):.3f} s of CPU"
    load, cores = os.getloadavg()[0], os.cpu_count() or 1
    if min(walls) > START_BUDGET_S and load >= cores:  # waiting for a core is not start-up time
        pytest.skip(f"machine saturated (load {load:.1f} on {cores} cores): best wall {min(walls):.3f} s, CPU "
                    f"{min(cpus):.3f} s within the budget")
    assert min(walls) <= START_BUDGET_S, f"harness {flag}: best of {len(walls)} took {min(walls):.3f} s"


def test_help_lists_every_command() -> None:
    import typer

    from harness.cli.main import app

    group = typer.main.get_command(app)
    names = group.list_commands(typer.Context(group))  # type: ignore[attr-defined]
    assert {"run", "synth", "failure-map", "vocab", "eval", "sweep", "datasets"} <= set(names)
    listed = _python("-m", "harness", "--help").stdout
    commands = listed.split("Commands:")[1].split()
    assert [n for n in names if n not in commands] == []


def _command(name: str) -> Any:
    """The click command ``harness NAME`` as the root builds it when it is named."""
    import typer

    from harness.cli.main import app

    group = typer.main.get_command(app)
    return group.get_command(typer.Context(group), name)  # type: ignore[attr-defined]


def test_failure_map_options_are_its_config_fields() -> None:
    """Every option of `harness failure-map` that sets a FailureMapConfig field has that field's description as
    its help and the field's default as its default (the grids as comma-separated text)."""
    from harness.cli.failure_map import FIELDS
    from harness.experiments.failure_map.grid import FailureMapConfig

    options = {p.name: p for p in _command("failure-map").params}
    for name, path in {**FIELDS, "lighting": "lighting", "wind": "wind", "system": "systems"}.items():
        field = FailureMapConfig.model_fields[path]
        assert (options[name].help or "").startswith(field.description or "?"), name
        if name in ("lighting", "wind"):
            assert [float(v) for v in options[name].default.split(",")] == field.default
        elif name != "system":
            assert options[name].default == field.default, name
    assert options["system"].required and options["backend"].help.endswith("One of: auto | local | docker.")
    assert options["timeout"].opts == ["--timeout"] and options["repeats"].opts == ["--repeats", "-r"]


def test_synth_options_are_generator_fields_and_reach_the_params() -> None:
    """`harness synth`'s generator options carry the SynthParams field's description; unset they keep the preset's
    value, given they reach the nested field they name (motion, gps, camera)."""
    from harness.cli.options import model_field, nested_values
    from harness.cli.synth import FIELDS, FLAGS
    from harness.synth.presets import SynthParams

    options = {p.name: p for p in _command("synth").params}
    for name, path in {**FIELDS, **FLAGS}.items():
        assert (options[name].help or "").startswith(model_field(SynthParams, path).description or "?"), name
        assert options[name].default in (None, False), name
    assert options["motion"].help.endswith("One of: trail | drone | survey | sideways. Unset: the preset's value.")
    given = nested_values({"length_m": 3.0, "gps_rate": 1.0, "fps": None, "return_leg": True}, {**FIELDS, **FLAGS})
    assert given == {"motion": {"length_m": 3.0, "return_leg": True}, "gps": {"rate_hz": 1.0}}
