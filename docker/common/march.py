"""march.py ROOT MARCH: make every CMake file under ROOT compile for the portable baseline ``-march=MARCH``.

Every ``-march=native`` in a ``CMakeLists.txt`` or ``*.cmake`` becomes ``-march=MARCH``, so a library, its
third-party code and the harness driver share one instruction set and one Eigen alignment (a mismatch is heap
corruption at run time, not a compile error) and an image built on one machine runs on another. Sub-projects that
set no ``-march`` get it from the cmake command line (``-DCMAKE_CXX_FLAGS=-march=MARCH``); ``check_std.sh`` then
checks every compile command. Prints how many files it changed (0 is fine: not every tree hard-codes native).
"""

import re
import sys
from pathlib import Path

root, march = Path(sys.argv[1]), sys.argv[2]
if not re.fullmatch(r"[A-Za-z0-9._-]+", march) or march == "native":
    sys.exit(f"march.py: {march!r} is not a portable -march value (e.g. x86-64-v2, armv8-a)")
changed = 0
for path in sorted(root.rglob("*")):
    if not path.is_file() or not (path.name == "CMakeLists.txt" or path.suffix == ".cmake"):
        continue
    text = path.read_text(errors="surrogateescape")
    new = text.replace("-march=native", f"-march={march}")
    if new != text:
        path.write_text(new, errors="surrogateescape")
        changed += 1
        print(f"march: {path.relative_to(root)}: -march=native -> -march={march}", file=sys.stderr)
print(f"march: {changed} CMake file(s) under {root} now use -march={march}", file=sys.stderr)
