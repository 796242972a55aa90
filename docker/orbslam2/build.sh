#!/bin/sh
# Build ORB-SLAM2 (DBoW2, g2o, library without viewer) and the harness driver inside the image.
set -eux
export HOME=/tmp/build-home   # keep CMake's user package registry out of the way
ROOT=/src/ORB_SLAM2
python3 /src/harness/orbslam2/patch.py "$ROOT"
for lib in DBoW2 g2o; do
    cmake -S "$ROOT/Thirdparty/$lib" -B "$ROOT/Thirdparty/$lib/build" -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_CXX_FLAGS="-std=c++11" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
    make -C "$ROOT/Thirdparty/$lib/build" -j"$(nproc)"
    # fix 8 of building-on-debian12.md: g2o must be C++11 like ORB-SLAM2 (aligned-new mismatch otherwise)
    sh /src/harness/common/check_std.sh "$ROOT/Thirdparty/$lib/build" "-std=c++11"
done
cmake -S /src/harness/orbslam2 -B /src/build -DORB_ROOT="$ROOT" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C /src/build -j"$(nproc)"
sh /src/harness/common/check_std.sh /src/build "-std=c++11"
sh /src/harness/common/check_std.sh /src/build "-march=native"
make -C /src/build install
ldconfig
rm -rf /src/build "$ROOT/Thirdparty/DBoW2/build" "$ROOT/Thirdparty/g2o/build"
# smoke test: the driver starts and refuses missing arguments with its own message
if harness-orbslam2-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
