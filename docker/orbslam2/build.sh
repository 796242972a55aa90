#!/bin/sh
# Build ORB-SLAM2 (DBoW2, g2o, library without viewer) and the harness driver inside the image, every part with
# -std=c++11 and the same portable -march (Eigen's alignment must agree across the library boundaries).
set -eux
export HOME=/tmp/build-home   # keep CMake's user package registry out of the way
: "${HARNESS_MARCH:?HARNESS_MARCH must name the portable -march baseline}"
ROOT=/src/ORB_SLAM2
python3 /src/harness/orbslam2/patch.py "$ROOT"
python3 /src/harness/common/march.py "$ROOT" "$HARNESS_MARCH"
for lib in DBoW2 g2o; do
    cmake -S "$ROOT/Thirdparty/$lib" -B "$ROOT/Thirdparty/$lib/build" -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_CXX_FLAGS="-std=c++11 -march=$HARNESS_MARCH" -DCMAKE_C_FLAGS="-march=$HARNESS_MARCH" \
        -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
    make -C "$ROOT/Thirdparty/$lib/build" -j"$(nproc)"
    sh /src/harness/common/check_std.sh "$ROOT/Thirdparty/$lib/build" "-std=c++11"
    sh /src/harness/common/check_std.sh "$ROOT/Thirdparty/$lib/build" "-march=$HARNESS_MARCH"
done
cmake -S /src/harness/orbslam2 -B /src/build -DORB_ROOT="$ROOT" -DHARNESS_MARCH="$HARNESS_MARCH" \
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C /src/build -j"$(nproc)"
sh /src/harness/common/check_std.sh /src/build "-std=c++11"
sh /src/harness/common/check_std.sh /src/build "-march=$HARNESS_MARCH"
make -C /src/build install
ldconfig
rm -rf /src/build "$ROOT/Thirdparty/DBoW2/build" "$ROOT/Thirdparty/g2o/build"
# smoke test: the driver starts and refuses missing arguments with its own message
if harness-orbslam2-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
