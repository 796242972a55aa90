# LSD-SLAM core (tum-vision/lsd_slam, pinned) + g2o 20160424_git on Debian 12 without ROS, with the harness's headless driver.
#   harness build --system lsd_slam                       # clones LSD_URL/G2O_URL at their refs (network)
#   harness build --system lsd_slam --source DIR          # DIR holds lsd_slam/ and g2o/ checkouts: offline, Debian packages only
# Fixes from shared/reference/building-on-debian12.md are applied by patch.py at build time. -march=native: the
# image runs on CPUs like the build machine's.
ARG BASE_IMAGE=debian:bookworm
FROM ${BASE_IMAGE}

ARG LSD_URL=https://github.com/tum-vision/lsd_slam.git
ARG LSD_REF=d1e6f0e1a027889985d2e6b4c0fe7a90b0c75067
ARG G2O_URL=https://github.com/RainerKuemmerle/g2o.git
ARG G2O_REF=21b7ce45c9c129879f800a7047d3e4be7251444f
ARG HARNESS_SYSTEM=lsd_slam
ARG HARNESS_UPSTREAM_REF=lsd_slam@d1e6f0e1a027,g2o@21b7ce45c9c1
ARG HARNESS_VERSION=unknown
ARG HARNESS_SOURCE=git
LABEL org.forest-slam-harness.system="${HARNESS_SYSTEM}" \
      org.forest-slam-harness.upstream-ref="${HARNESS_UPSTREAM_REF}" \
      org.forest-slam-harness.version="${HARNESS_VERSION}" \
      org.forest-slam-harness.source="${HARNESS_SOURCE}"
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8
CMD ["harness-lsd_slam-driver"]

COPY host-ca/ /usr/local/share/ca-certificates/
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential cmake pkg-config python3 git ca-certificates \
       libopencv-dev libeigen3-dev libsuitesparse-dev libboost-system-dev libboost-thread-dev \
    && update-ca-certificates \
    && rm -rf /var/lib/apt/lists/*

COPY . /src/harness/lsd_slam-context/
RUN set -eux; \
    mkdir -p /src/harness; \
    cp -a /src/harness/lsd_slam-context/common /src/harness/common; \
    cp -a /src/harness/lsd_slam-context /src/harness/lsd_slam; \
    mv /src/harness/lsd_slam/upstream /src/upstream; \
    sh /src/harness/common/fetch.sh lsd_slam "${LSD_URL}" "${LSD_REF}"; sh /src/harness/common/fetch.sh g2o "${G2O_URL}" "${G2O_REF}"; \
    sh /src/harness/lsd_slam/build.sh; \
    rm -rf /src/upstream /src/harness/lsd_slam-context /src/lsd_slam/.git /src/g2o/.git
