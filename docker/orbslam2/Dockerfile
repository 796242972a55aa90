# ORB-SLAM2 (raulmur/ORB_SLAM2, pinned) on Debian 12 without ROS or Pangolin, with the harness's headless driver.
#   harness build --system orbslam2                  # clones ORBSLAM2_URL at ORBSLAM2_REF (network)
#   harness build --system orbslam2 --source SRC     # SRC = an ORB_SLAM2 checkout or archive: offline, Debian packages only
# patch.py applies the scripted Debian 12 fixes at build time; each fails the build loudly if upstream differs.
ARG BASE_IMAGE=debian:bookworm
FROM ${BASE_IMAGE}
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8

# The toolchain layer is byte-identical in the four classic images (orbslam2, dso, lsd_slam, svo), so the engine
# installs it once and the other three builds reuse it from the cache. Nothing system-specific comes before it.
COPY host-ca/ /usr/local/share/ca-certificates/
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential cmake pkg-config python3 git ca-certificates \
       libopencv-dev libeigen3-dev libsuitesparse-dev libboost-system-dev libboost-thread-dev libzip-dev \
    && update-ca-certificates \
    && rm -rf /var/lib/apt/lists/*

ARG ORBSLAM2_URL=https://github.com/raulmur/ORB_SLAM2.git
ARG ORBSLAM2_REF=f2e6f51cdc8d067655d90a78c06261378e07e8f3
ARG HARNESS_SYSTEM=orbslam2
ARG HARNESS_UPSTREAM_REF=ORB_SLAM2@f2e6f51cdc8d
ARG HARNESS_VERSION=unknown
ARG HARNESS_SOURCE=git
# One portable instruction-set baseline for the library, its third-party code and the driver (never native): the
# same Eigen alignment on both sides of every library boundary, and an image that runs on any CPU of the baseline.
ARG HARNESS_MARCH=x86-64-v2
LABEL org.forest-slam-harness.system="${HARNESS_SYSTEM}" \
      org.forest-slam-harness.upstream-ref="${HARNESS_UPSTREAM_REF}" \
      org.forest-slam-harness.version="${HARNESS_VERSION}" \
      org.forest-slam-harness.source="${HARNESS_SOURCE}" \
      org.forest-slam-harness.march="${HARNESS_MARCH}"
CMD ["harness-orbslam2-driver"]

COPY . /src/harness/orbslam2-context/
RUN set -eux; \
    mkdir -p /src/harness; \
    cp -a /src/harness/orbslam2-context/common /src/harness/common; \
    cp -a /src/harness/orbslam2-context /src/harness/orbslam2; \
    mv /src/harness/orbslam2/upstream /src/upstream; \
    sh /src/harness/common/fetch.sh ORB_SLAM2 "${ORBSLAM2_URL}" "${ORBSLAM2_REF}"; \
    HARNESS_MARCH="${HARNESS_MARCH}" sh /src/harness/orbslam2/build.sh; \
    rm -rf /src/upstream /src/harness/orbslam2-context /src/ORB_SLAM2/.git
