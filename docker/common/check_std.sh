#!/bin/sh
# check_std.sh BUILD_DIR FLAG [all|c++]: every compile command of a CMake build (compile_commands.json) carries FLAG.
# Guards the harness's rule that a library and everything linked to it share -std / -march (Eigen alignment).
# With "c++" (the default for -std flags) only C++ translation units are checked: C files (g2o's os_specific.c)
# are compiled by cc and take no C++ standard; "all" checks every command (use it for -march). A command that
# still carries -march=native always fails the check.
set -eu
db="$1/compile_commands.json"; flag="$2"
case "$flag" in -std=*) scope="${3:-c++}" ;; *) scope="${3:-all}" ;; esac
[ -s "$db" ] || { echo "check_std: $db missing" >&2; exit 1; }
if [ "$scope" = "c++" ]; then
    pattern='"file": *"[^"]*\.(cc|cpp|cxx|C)"'
else
    pattern='"file"'
fi
# compile_commands.json has one "command" and one "file" line per entry: pair them up.
cmds=$(awk '/"command"/ {c=$0} /"file"/ {print c " " $0}' "$db" | grep -E -- "$pattern" || true)
total=$(printf '%s\n' "$cmds" | grep -c . || true)
[ "$total" != 0 ] || { echo "check_std: no $scope compile commands in $db" >&2; exit 1; }
bad=$(printf '%s\n' "$cmds" | grep -v -c -- "$flag" || true)
native=$(printf '%s\n' "$cmds" | grep -c -- "-march=native" || true)
if [ "$bad" != 0 ] || [ "$native" != 0 ]; then
    echo "check_std: $bad of $total $scope compile commands in $1 lack $flag, $native use -march=native" >&2
    printf '%s\n' "$cmds" | grep -v -- "$flag" | head -n 3 >&2
    printf '%s\n' "$cmds" | grep -- "-march=native" | head -n 3 >&2
    exit 1
fi
echo "check_std: all $total $scope compile commands in $1 use $flag"
