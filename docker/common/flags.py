"""flags.py BUILD_DIR SOURCE_SUBSTRING: the compile flags CMake used for a library source file (defines, include
paths, -std, -march, -O), from BUILD_DIR/compile_commands.json, so a driver compiles with exactly the library's."""

import json
import shlex
import sys

db = json.load(open(f"{sys.argv[1]}/compile_commands.json"))
entry = next((e for e in db if sys.argv[2] in e["file"]), None)
if entry is None:
    sys.exit(f"flags.py: no compile command for *{sys.argv[2]}* in {sys.argv[1]}")
args = entry.get("arguments") or shlex.split(entry["command"])
out, skip = [], False
for a in args[1:]:
    if skip:
        skip = False
        continue
    if a in ("-o", "-c", "-MF", "-MT", "-MQ"):
        skip = True
        continue
    if a == entry["file"] or a.endswith((".cpp", ".cc", ".c")) or a in ("-MD", "-MMD"):
        continue
    if a.startswith("-I") and not a[2:].startswith("/"):
        a = "-I" + entry["directory"] + "/" + a[2:]
    out.append(a)
print(" ".join(shlex.quote(a) for a in out))
