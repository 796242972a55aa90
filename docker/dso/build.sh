#!/bin/sh
# Build libdso (no Pangolin: no viewer, no dso_dataset) and the harness driver with exactly libdso's flags.
set -eux
export HOME=/tmp/build-home
ROOT=/src/dso
python3 /src/harness/dso/patch.py "$ROOT"
cmake -S "$ROOT" -B "$ROOT/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_DISABLE_FIND_PACKAGE_Pangolin=ON \
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C "$ROOT/build" -j"$(nproc)" dso
FLAGS="$(python3 /src/harness/common/flags.py "$ROOT/build" src/FullSystem/FullSystem.cpp)"
echo "driver flags: $FLAGS"
ZIP=""; [ -f /usr/lib/x86_64-linux-gnu/libzip.so ] && ZIP="-lzip"
# shellcheck disable=SC2086
g++ $FLAGS -I/src/harness/common /src/harness/dso/driver.cpp -o /usr/local/bin/harness-dso-driver \
    "$ROOT/build/lib/libdso.a" $(pkg-config --libs opencv4) -lboost_system -lboost_thread -lcxsparse $ZIP -lpthread
rm -rf "$ROOT/build"
if harness-dso-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
