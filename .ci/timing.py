"""What a `.ci/run` cost, written as the markdown the README quotes (experiments/results/ci_timing.md).

    python .ci/timing.py --log CI_LOG --junit JUNIT_XML > experiments/results/ci_timing.md

CI_LOG is what `.ci/run` printed: its "built SYSTEM in N s" lines give the image build times, "ci run took N s"
the whole run's, its `docker system df` the images' disk. JUNIT_XML is the pytest JUnit report of its test phase
(PYTEST_ADDOPTS="--junitxml=FILE"): its testsuite ``time`` is the test phase's wall time, its test cases give each
test file's summed time. Standard library only: it runs on whatever Python the machine has.
"""

from __future__ import annotations

import argparse
import re
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

BUILT = re.compile(r"^built (?P<system>\S+) in (?P<seconds>\d+) s$", re.M)
TOOK = re.compile(r"^ci run took (?P<seconds>\d+) s$", re.M)
IMAGES = re.compile(r"^Images\s+(?P<count>\d+)\s+\d+\s+(?P<size>\S+)", re.M)  # a line of `docker system df`
SLOWEST = 12


def minutes(seconds: float) -> str:
    """``M min S s`` (whole seconds)."""
    m, s = divmod(round(seconds), 60)
    return f"{m} min {s} s"


def summary(log: str, junit: ET.Element) -> str:
    """The markdown: image builds, the test phase (tests, outcomes, wall time, summed time) and the slowest files."""
    suite = junit if junit.tag == "testsuite" else junit.find("testsuite")
    if suite is None:
        raise ValueError("no <testsuite> element in the JUnit report")
    cases = suite.findall("testcase")
    outcome: dict[str, int] = defaultdict(int)
    per_file: dict[str, float] = defaultdict(float)
    for case in cases:
        kind = next((c.tag for c in case if c.tag in ("failure", "error", "skipped")), "passed")
        outcome[kind] += 1
        per_file[case.get("classname", "").split(".")[-1] + ".py"] += float(case.get("time", 0.0))
    built = [(m["system"], int(m["seconds"])) for m in BUILT.finditer(log)]
    wall = float(suite.get("time", 0.0))
    total = sum(per_file.values())
    lines = ["| phase | wall time |", "|---|---|"]
    lines += [f"| image {system} | {minutes(s)} |" for system, s in built]
    lines.append(f"| tests ({len(cases)}: {', '.join(f'{v} {k}' for k, v in sorted(outcome.items()))}) | "
                 f"{minutes(wall)} |")
    lines += [f"| the whole run, from the installs to the end of the tests | {minutes(int(m['seconds']))} |"
              for m in TOOK.finditer(log)]
    disk = IMAGES.search(log)
    if disk:
        lines += ["", f"Images in the engine after the builds (`docker system df`, the base image among them): "
                  f"{disk['count']}, {disk['size']}."]
    lines += ["", f"Summed over the tests: {minutes(total)}, {total / wall:.2f} times the wall time of the test "
              f"phase. The {SLOWEST} test files of most summed time:", "",
              "| file | summed time |", "|---|---|"]
    for name, seconds in sorted(per_file.items(), key=lambda kv: -kv[1])[:SLOWEST]:
        lines.append(f"| `tests/{name}` | {minutes(seconds)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--log", type=Path, required=True, help="what .ci/run printed")
    parser.add_argument("--junit", type=Path, required=True, help="the JUnit XML of its test phase")
    args = parser.parse_args(argv)
    try:
        log = args.log.read_text(errors="replace")
    except OSError as exc:
        print(f"error: {args.log}: {exc.strerror}", file=sys.stderr)
        return 1
    try:
        text = summary(log, ET.parse(args.junit).getroot())
    except (OSError, ET.ParseError, ValueError) as exc:
        print(f"error: {args.junit}: {exc}; expected pytest's JUnit XML (--junitxml)", file=sys.stderr)
        return 1
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
