# ORB-SLAM2 (raulmur/ORB_SLAM2, pinned) on Debian 12 without ROS or Pangolin, with the harness's headless driver.
#   harness build --system orbslam2                       # clones ORBSLAM2_URL at ORBSLAM2_REF (network)
#   harness build --system orbslam2 --source DIR          # DIR = an ORB_SLAM2 checkout: offline, Debian packages only
# Fixes from shared/reference/building-on-debian12.md are applied by patch.py at build time. -march=native: the
# image runs on CPUs like the build machine's.
ARG BASE_IMAGE=debian:bookworm
FROM ${BASE_IMAGE}

ARG ORBSLAM2_URL=https://github.com/raulmur/ORB_SLAM2.git
ARG ORBSLAM2_REF=f2e6f51cdc8d067655d90a78c06261378e07e8f3
ARG HARNESS_SYSTEM=orbslam2
ARG HARNESS_UPSTREAM_REF=ORB_SLAM2@f2e6f51cdc8d
ARG HARNESS_VERSION=unknown
ARG HARNESS_SOURCE=git
LABEL org.forest-slam-harness.system="${HARNESS_SYSTEM}" \
      org.forest-slam-harness.upstream-ref="${HARNESS_UPSTREAM_REF}" \
      org.forest-slam-harness.version="${HARNESS_VERSION}" \
      org.forest-slam-harness.source="${HARNESS_SOURCE}"
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8
CMD ["harness-orbslam2-driver"]

COPY host-ca/ /usr/local/share/ca-certificates/
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential cmake pkg-config python3 git ca-certificates \
       libopencv-dev libeigen3-dev \
    && update-ca-certificates \
    && rm -rf /var/lib/apt/lists/*

COPY . /src/harness/orbslam2-context/
RUN set -eux; \
    mkdir -p /src/harness; \
    cp -a /src/harness/orbslam2-context/common /src/harness/common; \
    cp -a /src/harness/orbslam2-context /src/harness/orbslam2; \
    mv /src/harness/orbslam2/upstream /src/upstream; \
    sh /src/harness/common/fetch.sh ORB_SLAM2 "${ORBSLAM2_URL}" "${ORBSLAM2_REF}"; \
    sh /src/harness/orbslam2/build.sh; \
    rm -rf /src/upstream /src/harness/orbslam2-context /src/ORB_SLAM2/.git
