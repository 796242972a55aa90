#!/bin/sh
# Build g2o 20160424_git (unmodified), liblsdslam (core without ROS) and the harness driver.
set -eux
export HOME=/tmp/build-home
cmake -S /src/g2o -B /src/g2o/build -DCMAKE_BUILD_TYPE=Release -DG2O_BUILD_APPS=OFF -DG2O_BUILD_EXAMPLES=OFF \
    -DG2O_USE_OPENGL=OFF -DCMAKE_INSTALL_PREFIX=/usr/local -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C /src/g2o/build -j"$(nproc)" install
sh /src/harness/common/check_std.sh /src/g2o/build "-std=c++11"   # matches LSD's -std=c++0x
ldconfig
ROOT=/src/lsd_slam/lsd_slam_core
python3 /src/harness/lsd_slam/patch.py "$ROOT"
cmake -S /src/harness/lsd_slam -B /src/build -DLSD_ROOT="$ROOT" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C /src/build -j"$(nproc)" install
sh /src/harness/common/check_std.sh /src/build "-std=c++0x"
ldconfig
rm -rf /src/build /src/g2o/build
if harness-lsd_slam-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
