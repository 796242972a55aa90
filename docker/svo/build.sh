#!/bin/sh
# Build Sophus -> fast -> vikit_common -> svo (plain CMake, USE_ROS FALSE) and the harness driver with svo's flags,
# every part with the same portable -march (Sophus::SE3 crosses every library boundary: one Eigen alignment).
set -eux
export HOME=/tmp/build-home
: "${HARNESS_MARCH:?HARNESS_MARCH must name the portable -march baseline}"
python3 /src/harness/svo/patch.py /src
for tree in Sophus fast rpg_vikit rpg_svo; do python3 /src/harness/common/march.py "/src/$tree" "$HARNESS_MARCH"; done
VK=/src/rpg_vikit/vikit_common
SVO=/src/rpg_svo/svo
CM="-DCMAKE_BUILD_TYPE=Release -DCMAKE_EXPORT_COMPILE_COMMANDS=ON"
# shellcheck disable=SC2086
cmake -S /src/Sophus -B /src/Sophus/build $CM -DCMAKE_CXX_FLAGS="-march=$HARNESS_MARCH"
make -C /src/Sophus/build -j"$(nproc)"
# shellcheck disable=SC2086
cmake -S /src/fast -B /src/fast/build $CM -DCMAKE_CXX_FLAGS="-march=$HARNESS_MARCH"
make -C /src/fast/build -j"$(nproc)"
# shellcheck disable=SC2086
cmake -S "$VK" -B "$VK/build" $CM -DSophus_DIR=/src/Sophus/build
make -C "$VK/build" -j"$(nproc)"
# shellcheck disable=SC2086
cmake -S "$SVO" -B "$SVO/build" $CM -DSophus_DIR=/src/Sophus/build -Dfast_DIR=/src/fast/build \
    -Dvikit_common_DIR="$VK/build"
make -C "$SVO/build" -j"$(nproc)" svo
for b in /src/Sophus/build /src/fast/build "$VK/build" "$SVO/build"; do
    sh /src/harness/common/check_std.sh "$b" "-march=$HARNESS_MARCH"
done
FLAGS="$(python3 /src/harness/common/flags.py "$SVO/build" src/frame_handler_mono.cpp)"
echo "driver flags: $FLAGS"
case "$FLAGS" in *"-march=$HARNESS_MARCH"*) ;; *) echo "driver flags lack -march=$HARNESS_MARCH" >&2; exit 1 ;; esac
mkdir -p /usr/local/lib
cp -a "$SVO"/lib/*.so* "$VK"/lib/*.so* /usr/local/lib/
find /src/fast/build /src/Sophus/build -name '*.so*' -exec cp -a {} /usr/local/lib/ \; ; ldconfig
# shellcheck disable=SC2086
g++ $FLAGS -I/src/harness/common -I"$SVO/include" -I"$VK/include" -I/src/Sophus -I/src/fast/include \
    /src/harness/svo/driver.cpp -o /usr/local/bin/harness-svo-driver \
    -L/usr/local/lib -lsvo -lvikit_common -lSophus -lfast $(pkg-config --libs opencv4) -lboost_thread -lboost_system \
    -lpthread -Wl,-rpath,/usr/local/lib
rm -rf /src/Sophus/build /src/fast/build "$VK/build" "$SVO/build"
if harness-svo-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
