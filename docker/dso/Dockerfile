# DSO (JakobEngel/dso, pinned) on Debian 12 without Pangolin (no viewer), with the harness's headless driver.
#   harness build --system dso                       # clones DSO_URL at DSO_REF (network)
#   harness build --system dso --source SRC          # SRC = a dso checkout or archive: offline, Debian packages only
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

ARG DSO_URL=https://github.com/JakobEngel/dso.git
ARG DSO_REF=7b0c99f01d238f801c625beaff90240bcb007198
ARG HARNESS_SYSTEM=dso
ARG HARNESS_UPSTREAM_REF=dso@7b0c99f01d23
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
CMD ["harness-dso-driver"]

COPY . /src/harness/dso-context/
RUN set -eux; \
    mkdir -p /src/harness; \
    cp -a /src/harness/dso-context/common /src/harness/common; \
    cp -a /src/harness/dso-context /src/harness/dso; \
    mv /src/harness/dso/upstream /src/upstream; \
    sh /src/harness/common/fetch.sh dso "${DSO_URL}" "${DSO_REF}"; \
    HARNESS_MARCH="${HARNESS_MARCH}" sh /src/harness/dso/build.sh; \
    rm -rf /src/upstream /src/harness/dso-context /src/dso/.git
