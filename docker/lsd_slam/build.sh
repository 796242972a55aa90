#!/bin/sh
# Build g2o 20160424_git (unmodified; only the libraries LSD-SLAM links), liblsdslam (core without ROS) and the
# harness driver, all with -std=c++11/c++0x and the same portable -march.
set -eux
export HOME=/tmp/build-home
: "${HARNESS_MARCH:?HARNESS_MARCH must name the portable -march baseline}"
python3 /src/harness/common/march.py /src/g2o "$HARNESS_MARCH"
cmake -S /src/g2o -B /src/g2o/build -DCMAKE_BUILD_TYPE=Release -DG2O_BUILD_APPS=OFF -DG2O_BUILD_EXAMPLES=OFF \
    -DG2O_USE_OPENGL=OFF -DBUILD_WITH_MARCH_NATIVE=OFF -DCMAKE_CXX_FLAGS="-march=$HARNESS_MARCH" \
    -DCMAKE_C_FLAGS="-march=$HARNESS_MARCH" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
G2O_TARGETS="core stuff solver_csparse csparse_extension types_sim3 types_sba types_slam3d"
# shellcheck disable=SC2086
make -C /src/g2o/build -j"$(nproc)" $G2O_TARGETS
sh /src/harness/common/check_std.sh /src/g2o/build "-std=c++11"   # matches LSD's -std=c++0x
sh /src/harness/common/check_std.sh /src/g2o/build "-march=$HARNESS_MARCH"
mkdir -p /usr/local/lib
cp -a /src/g2o/lib/libg2o_*.so* /usr/local/lib/
ldconfig
ROOT=/src/lsd_slam/lsd_slam_core
python3 /src/harness/lsd_slam/patch.py "$ROOT"
cmake -S /src/harness/lsd_slam -B /src/build -DLSD_ROOT="$ROOT" -DG2O_ROOT=/src/g2o -DHARNESS_MARCH="$HARNESS_MARCH" \
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C /src/build -j"$(nproc)" install
sh /src/harness/common/check_std.sh /src/build "-std=c++0x"
sh /src/harness/common/check_std.sh /src/build "-march=$HARNESS_MARCH"
ldconfig
rm -rf /src/build /src/g2o/build
if harness-lsd_slam-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
