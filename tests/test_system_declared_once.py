"""A system is one runner module and its ``docker/<system>/`` folder: the core names no system, every pinned commit
and checksum stands in one declaration, and what the core keeps of a system is derived from the registry."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

from harness.calibration import DistortionModel
from harness.images.build import image_specs
from harness.run.systems import registry

ROOT = Path(__file__).resolve().parents[1]
ALLOWED = {"harness/run/systems.py"}  # the core's one entry point to the registry
TOKEN = re.compile(r"[A-Za-z0-9_]+")


def _docstrings(tree: ast.Module) -> set[int]:
    """ids of the string constants that are docstrings (prose, not data)."""
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
    return ids


def system_literals(root: Path, names: set[str]) -> list[str]:
    """``path:line: 'literal'`` for every string constant under ``root/harness`` (docstrings aside) with a word
    that is a system name, outside the allowed files."""
    found = []
    for path in sorted((root / "harness").rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel in ALLOWED:
            continue
        tree = ast.parse(path.read_text(), filename=rel)
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
                    and names & set(TOKEN.findall(node.value))):
                found.append(f"{rel}:{node.lineno}: {node.value!r}")
    return found


def test_the_core_names_no_system() -> None:
    names = set(registry())
    assert {"orbslam2", "dso", "colmap"} <= names  # the names looked for are the real ones
    assert system_literals(ROOT, names) == []


def test_the_count_sees_a_system_name(tmp_path: Path) -> None:
    (tmp_path / "harness" / "experiments").mkdir(parents=True)
    (tmp_path / "harness" / "table.py").write_text('"""Names dso in prose."""\nSPEC = {"dso": 1, "x": f"run {1} on svo"}\n')
    (tmp_path / "harness" / "experiments" / "study.py").write_text('A = "dso"\n')
    assert system_literals(tmp_path, {"dso", "svo"}) == [
        "harness/experiments/study.py:1: 'dso'", "harness/table.py:2: 'dso'", "harness/table.py:2: ' on svo'"]


def _pins(text: str) -> list[str]:
    return re.findall(r"\b[0-9a-f]{40}\b|\b[0-9a-f]{64}\b", text)


def test_every_pin_stands_in_one_python_file() -> None:
    specs = image_specs()
    declared = [c.ref for s in specs.values() for c in s.components] + [h for s in specs.values() for h in s.source_sha256]
    assert len(declared) == len(set(declared)) >= 12
    where: dict[str, list[str]] = {}
    for path in sorted([*(ROOT / "harness").rglob("*.py"), *(ROOT / "runners").rglob("*.py")]):
        for pin in _pins(path.read_text()):
            where.setdefault(pin, []).append(path.relative_to(ROOT).as_posix())
    for pin in declared:
        assert len(where.get(pin, [])) == 1 and where[pin][0].startswith("runners/"), (pin, where.get(pin))


def test_image_specs_and_tags_follow_the_declarations() -> None:
    specs = image_specs()
    for name, cls in registry().items():
        image = cls.declaration.image
        assert (name in specs) == (image is not None) == ("docker" in cls.backends), name
        if image is None:
            continue
        assert specs[name].components == image.components and specs[name].source_sha256 == image.source_sha256
        assert cls.docker_image == f"forest-slam/{name}:" + __import__("harness").__version__
        assert (specs[name].context_dir / "Dockerfile").is_file()


@pytest.mark.parametrize("name", sorted(registry()))
def test_declared_capabilities_match_the_parameters(name: str) -> None:
    cls = registry()[name]
    caps = cls.declaration.capabilities
    field = cls.Params.model_fields.get("pacing")
    offered = tuple(m.value for m in field.annotation) if field is not None else ()  # type: ignore[union-attr]
    assert caps.pacing == offered, name
    assert DistortionModel.none in caps.camera_models and len(set(caps.camera_models)) == len(caps.camera_models)


COEFFS = {DistortionModel.none: [], DistortionModel.radtan: [0.01, -0.002, 0.0, 0.0],
          DistortionModel.equidistant: [0.01, 0.002, 0.0, 0.0], DistortionModel.fov: [0.9]}  # fmt: skip


@pytest.mark.parametrize("model", list(DistortionModel))
def test_declared_camera_models_are_those_the_settings_take(model: DistortionModel, vocab: Path,
                                                            tmp_path: Path) -> None:  # fmt: skip
    """Every system prepares a run on a camera it declares and refuses one it does not (its settings exporter)."""
    from harness.calibration import Calibration
    from harness.datasets.canonical import CanonicalWriter, read_canonical
    from harness.errors import CalibrationError
    from harness.run.systems import get_runner

    cal = Calibration(width=64, height=48, fx=50.0, fy=50.0, cx=31.5, cy=23.5, fps=10.0, distortion=model,
                      distortion_coeffs=COEFFS[model])  # fmt: skip
    with CanonicalWriter(tmp_path / "seq", cal) as writer:
        for i in range(2):
            writer.write(10.0 + 0.1 * i, np.full((48, 64), 40 * i, np.uint8))
    seq = read_canonical(tmp_path / "seq")
    for name, cls in registry().items():
        runner = get_runner(name)
        if model in cls.declaration.capabilities.camera_models:
            runner.prepare(seq, {}, tmp_path / name)
        else:
            with pytest.raises(CalibrationError):
                runner.prepare(seq, {}, tmp_path / name)
