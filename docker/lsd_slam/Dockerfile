# LSD-SLAM core (tum-vision/lsd_slam, pinned) + g2o 20160424_git on Debian 12 without ROS, with the harness's headless driver.
#   harness build --system lsd_slam                  # clones LSD_URL/G2O_URL at their refs (network)
#   harness build --system lsd_slam --source SRC     # SRC holds lsd_slam/ and g2o/ (a folder or an archive): offline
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

ARG LSD_URL=https://github.com/tum-vision/lsd_slam.git
ARG LSD_REF=d1e6f0e1a027889985d2e6b4c0fe7a90b0c75067
ARG G2O_URL=https://github.com/RainerKuemmerle/g2o.git
ARG G2O_REF=21b7ce45c9c129879f800a7047d3e4be7251444f
ARG HARNESS_SYSTEM=lsd_slam
ARG HARNESS_UPSTREAM_REF=lsd_slam@d1e6f0e1a027,g2o@21b7ce45c9c1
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
CMD ["harness-lsd_slam-driver"]

COPY . /src/harness/lsd_slam-context/
RUN set -eux; \
    mkdir -p /src/harness; \
    cp -a /src/harness/lsd_slam-context/common /src/harness/common; \
    cp -a /src/harness/lsd_slam-context /src/harness/lsd_slam; \
    mv /src/harness/lsd_slam/upstream /src/upstream; \
    sh /src/harness/common/fetch.sh lsd_slam "${LSD_URL}" "${LSD_REF}"; sh /src/harness/common/fetch.sh g2o "${G2O_URL}" "${G2O_REF}"; \
    HARNESS_MARCH="${HARNESS_MARCH}" sh /src/harness/lsd_slam/build.sh; \
    rm -rf /src/upstream /src/harness/lsd_slam-context /src/lsd_slam/.git /src/g2o/.git
