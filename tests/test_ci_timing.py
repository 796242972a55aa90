"""`.ci/timing.py` summarises a CI run from its log and the JUnit report of its tests (the README quotes the
summary of a run from a clean clone, experiments/results/ci_timing.md)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / ".ci" / "timing.py"

JUNIT = """<?xml version="1.0" encoding="utf-8"?>
<testsuites><testsuite name="pytest" errors="0" failures="1" skipped="1" tests="4" time="125.5">
<testcase classname="tests.test_a" name="test_one" time="100.0"/>
<testcase classname="tests.test_a" name="test_two" time="20.5"><failure message="boom"/></testcase>
<testcase classname="tests.test_b" name="test_three" time="130.0"/>
<testcase classname="tests.test_c" name="test_four" time="0.0"><skipped message="no data"/></testcase>
</testsuite></testsuites>
"""
LOG = "== images\nbuilt orbslam2 in 253 s\nnoise built x\nbuilt dso in 110 s\nTYPE  TOTAL  ACTIVE  SIZE\nImages          7         0         4.25GB    4.25GB (100%)\nci run took 3000 s\n"


def _module():  # the script is not a package module: load it from its path
    spec = importlib.util.spec_from_file_location("ci_timing", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_summary_of_builds_tests_and_slowest_files(tmp_path: Path) -> None:
    (tmp_path / "j.xml").write_text(JUNIT)
    (tmp_path / "ci.log").write_text(LOG)
    out = subprocess.run([sys.executable, str(SCRIPT), "--log", str(tmp_path / "ci.log"), "--junit",
                          str(tmp_path / "j.xml")], capture_output=True, text=True, check=True).stdout
    assert "| image orbslam2 | 4 min 13 s |\n| image dso | 1 min 50 s |\n" in out
    assert "| tests (4: 1 failure, 2 passed, 1 skipped) | 2 min 6 s |" in out
    assert "Images in the engine after the builds (`docker system df`, the base image among them): 7, 4.25GB." in out
    assert "| the whole run, from the installs to the end of the tests | 50 min 0 s |" in out
    assert "Summed over the tests: 4 min 10 s, 2.00 times the wall time of the test phase." in out
    # files by summed time: test_b (130 s) before test_a (120.5 s)
    assert out.index("`tests/test_b.py` | 2 min 10 s") < out.index("`tests/test_a.py` | 2 min 0 s")


def test_a_bad_report_is_an_error_naming_it(tmp_path: Path) -> None:
    (tmp_path / "j.xml").write_text("<testsuites><testsuite")
    (tmp_path / "ci.log").write_text(LOG)
    res = subprocess.run([sys.executable, str(SCRIPT), "--log", str(tmp_path / "ci.log"), "--junit",
                          str(tmp_path / "j.xml")], capture_output=True, text=True)
    assert res.returncode == 1 and res.stdout == ""
    assert res.stderr.startswith(f"error: {tmp_path / 'j.xml'}: ") and "expected pytest's JUnit XML" in res.stderr
    assert _module().minutes(3599.6) == "60 min 0 s"
