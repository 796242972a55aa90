#!/bin/sh
# Build libdso (no Pangolin: no viewer, no dso_dataset) and the harness driver with exactly libdso's flags.
set -eux
export HOME=/tmp/build-home
: "${HARNESS_MARCH:?HARNESS_MARCH must name the portable -march baseline}"
ROOT=/src/dso
python3 /src/harness/dso/patch.py "$ROOT"
python3 /src/harness/common/march.py "$ROOT" "$HARNESS_MARCH"
cmake -S "$ROOT" -B "$ROOT/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_DISABLE_FIND_PACKAGE_Pangolin=ON \
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C "$ROOT/build" -j"$(nproc)" dso
sh /src/harness/common/check_std.sh "$ROOT/build" "-march=$HARNESS_MARCH"
FLAGS="$(python3 /src/harness/common/flags.py "$ROOT/build" src/FullSystem/FullSystem.cpp)"
echo "driver flags: $FLAGS"
case "$FLAGS" in *"-march=$HARNESS_MARCH"*) ;; *) echo "driver flags lack -march=$HARNESS_MARCH" >&2; exit 1 ;; esac
ZIP=""; [ -f /usr/lib/x86_64-linux-gnu/libzip.so ] || [ -f /usr/lib/aarch64-linux-gnu/libzip.so ] && ZIP="-lzip"
# shellcheck disable=SC2086
g++ $FLAGS -I/src/harness/common /src/harness/dso/driver.cpp -o /usr/local/bin/harness-dso-driver \
    "$ROOT/build/lib/libdso.a" $(pkg-config --libs opencv4) -lboost_system -lboost_thread -lcxsparse $ZIP -lpthread
rm -rf "$ROOT/build"
if harness-dso-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
