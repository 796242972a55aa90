# SVO 1.0 (uzh-rpg/rpg_svo + rpg_vikit + fast + Sophus, pinned) on Debian 12 without ROS, with the harness's headless driver.
#   harness build --system svo                       # clones the four repositories at their refs (network)
#   harness build --system svo --source DIR          # DIR holds rpg_svo/ rpg_vikit/ fast/ Sophus/ checkouts: offline, Debian packages only
# Fixes from shared/reference/building-on-debian12.md are applied by patch.py at build time. svo and vikit are built without -march=native (the reference's alignment fix); the
# image runs on CPUs like the build machine's.
ARG BASE_IMAGE=debian:bookworm
FROM ${BASE_IMAGE}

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
LABEL org.forest-slam-harness.system="${HARNESS_SYSTEM}" \
      org.forest-slam-harness.upstream-ref="${HARNESS_UPSTREAM_REF}" \
      org.forest-slam-harness.version="${HARNESS_VERSION}" \
      org.forest-slam-harness.source="${HARNESS_SOURCE}"
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8
CMD ["harness-svo-driver"]

COPY host-ca/ /usr/local/share/ca-certificates/
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential cmake pkg-config python3 git ca-certificates \
       libopencv-dev libeigen3-dev libboost-system-dev libboost-thread-dev \
    && update-ca-certificates \
    && rm -rf /var/lib/apt/lists/*

COPY . /src/harness/svo-context/
RUN set -eux; \
    mkdir -p /src/harness; \
    cp -a /src/harness/svo-context/common /src/harness/common; \
    cp -a /src/harness/svo-context /src/harness/svo; \
    mv /src/harness/svo/upstream /src/upstream; \
    sh /src/harness/common/fetch.sh rpg_svo "${SVO_URL}" "${SVO_REF}"; sh /src/harness/common/fetch.sh rpg_vikit "${VIKIT_URL}" "${VIKIT_REF}"; sh /src/harness/common/fetch.sh fast "${FAST_URL}" "${FAST_REF}"; sh /src/harness/common/fetch.sh Sophus "${SOPHUS_URL}" "${SOPHUS_REF}"; \
    sh /src/harness/svo/build.sh; \
    rm -rf /src/upstream /src/harness/svo-context /src/rpg_svo/.git /src/rpg_vikit/.git /src/fast/.git /src/Sophus/.git
