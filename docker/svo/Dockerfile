# SVO 1.0 (uzh-rpg/rpg_svo + rpg_vikit + fast + Sophus, pinned) on Debian 12 without ROS, with the harness's headless driver.
#   harness build --system svo                       # clones the four repositories at their refs (network)
#   harness build --system svo --source SRC          # SRC holds rpg_svo/ rpg_vikit/ fast/ Sophus/ (a folder or an archive): offline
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

ARG SVO_URL=https://github.com/uzh-rpg/rpg_svo.git
ARG SVO_REF=d6161063b47f36ce78252ee4c4fedf3f6d8f2898
ARG VIKIT_URL=https://github.com/uzh-rpg/rpg_vikit.git
ARG VIKIT_REF=10871da6d84c8324212053c40f468c6ab4862ee0
ARG FAST_URL=https://github.com/uzh-rpg/fast.git
ARG FAST_REF=1153981a7d0263909e998789a5b5029412c28f5a
ARG SOPHUS_URL=https://github.com/strasdat/Sophus.git
ARG SOPHUS_REF=a621ff2e56c56c839a6c40418d42c3c254424b5c
ARG HARNESS_SYSTEM=svo
ARG HARNESS_UPSTREAM_REF=rpg_svo@d6161063b47f,rpg_vikit@10871da6d84c,fast@1153981a7d02,Sophus@a621ff2e56c5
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
CMD ["harness-svo-driver"]

COPY . /src/harness/svo-context/
RUN set -eux; \
    mkdir -p /src/harness; \
    cp -a /src/harness/svo-context/common /src/harness/common; \
    cp -a /src/harness/svo-context /src/harness/svo; \
    mv /src/harness/svo/upstream /src/upstream; \
    sh /src/harness/common/fetch.sh rpg_svo "${SVO_URL}" "${SVO_REF}"; sh /src/harness/common/fetch.sh rpg_vikit "${VIKIT_URL}" "${VIKIT_REF}"; sh /src/harness/common/fetch.sh fast "${FAST_URL}" "${FAST_REF}"; sh /src/harness/common/fetch.sh Sophus "${SOPHUS_URL}" "${SOPHUS_REF}"; \
    HARNESS_MARCH="${HARNESS_MARCH}" sh /src/harness/svo/build.sh; \
    rm -rf /src/upstream /src/harness/svo-context /src/rpg_svo/.git /src/rpg_vikit/.git /src/fast/.git /src/Sophus/.git
