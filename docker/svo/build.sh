#!/bin/sh
# Build Sophus -> fast -> vikit_common -> svo (plain CMake, USE_ROS FALSE) and the harness driver with svo's flags.
set -eux
export HOME=/tmp/build-home
python3 /src/harness/svo/patch.py /src
cmake -S /src/Sophus -B /src/Sophus/build -DCMAKE_BUILD_TYPE=Release
make -C /src/Sophus/build -j"$(nproc)"
cmake -S /src/fast -B /src/fast/build -DCMAKE_BUILD_TYPE=Release
make -C /src/fast/build -j"$(nproc)"
VK=/src/rpg_vikit/vikit_common
cmake -S "$VK" -B "$VK/build" -DCMAKE_BUILD_TYPE=Release -DSophus_DIR=/src/Sophus/build
make -C "$VK/build" -j"$(nproc)"
SVO=/src/rpg_svo/svo
cmake -S "$SVO" -B "$SVO/build" -DCMAKE_BUILD_TYPE=Release -DSophus_DIR=/src/Sophus/build \
    -Dfast_DIR=/src/fast/build -Dvikit_common_DIR="$VK/build" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
make -C "$SVO/build" -j"$(nproc)" svo
if grep -q -- "-march=native" "$SVO/build/compile_commands.json"; then echo "svo still has -march=native" >&2; exit 1; fi
FLAGS="$(python3 /src/harness/common/flags.py "$SVO/build" src/frame_handler_mono.cpp)"
echo "driver flags: $FLAGS"
mkdir -p /usr/local/lib
cp -a "$SVO"/lib/*.so* "$VK"/lib/*.so* /src/Sophus/build/*.so* /usr/local/lib/ 2>/dev/null || true
find /src/fast/build /src/Sophus/build -name '*.so*' -exec cp -a {} /usr/local/lib/ \; ; ldconfig
# shellcheck disable=SC2086
g++ $FLAGS -I/src/harness/common -I"$SVO/include" -I"$VK/include" -I/src/Sophus -I/src/fast/include \
    /src/harness/svo/driver.cpp -o /usr/local/bin/harness-svo-driver \
    -L/usr/local/lib -lsvo -lvikit_common -lSophus -lfast $(pkg-config --libs opencv4) -lboost_thread -lboost_system \
    -lpthread -Wl,-rpath,/usr/local/lib
rm -rf /src/Sophus/build /src/fast/build "$VK/build" "$SVO/build"
if harness-svo-driver 2>/tmp/err.txt; then exit 1; fi
grep -q "missing required argument" /tmp/err.txt
