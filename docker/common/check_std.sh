#!/bin/sh
# check_std.sh BUILD_DIR FLAG: every compile command of a CMake build (compile_commands.json) carries FLAG.
# Guards the harness's rule that a library and everything linked to it share -std / -march (Eigen alignment).
set -eu
db="$1/compile_commands.json"; flag="$2"
[ -s "$db" ] || { echo "check_std: $db missing" >&2; exit 1; }
total=$(grep -c '"command"' "$db" || true)
bad=$(grep '"command"' "$db" | grep -v -c -- "$flag" || true)
if [ "$bad" != 0 ]; then
    echo "check_std: $bad of $total compile commands in $1 lack $flag" >&2
    grep '"command"' "$db" | grep -v -- "$flag" | head -n 3 >&2
    exit 1
fi
echo "check_std: all $total compile commands in $1 use $flag"
