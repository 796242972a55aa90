# COLMAP 3.8 from Debian 12 (CPU build, runs headless), plus the harness package for its python runner child.
# Build with `harness build --system colmap`: the build context is this directory plus `harness-src/` and
# `host-ca/`, added by the builder. Few layers on purpose: the vfs storage driver copies the rootfs per layer.
ARG BASE_IMAGE=debian:bookworm
FROM ${BASE_IMAGE}

ARG HARNESS_SYSTEM=colmap
ARG HARNESS_UPSTREAM_REF=debian-bookworm-colmap-3.8
ARG HARNESS_VERSION=unknown
ARG HARNESS_SOURCE=packages
LABEL org.forest-slam-harness.system="${HARNESS_SYSTEM}" \
      org.forest-slam-harness.upstream-ref="${HARNESS_UPSTREAM_REF}" \
      org.forest-slam-harness.version="${HARNESS_VERSION}" \
      org.forest-slam-harness.source="${HARNESS_SOURCE}" \
      org.forest-slam-harness.python="/opt/venv/bin/python"
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8 PYTHONUNBUFFERED=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_CERT=/etc/ssl/certs/ca-certificates.crt QT_QPA_PLATFORM=offscreen \
    PATH=/opt/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
CMD ["colmap", "help"]

COPY host-ca/ /usr/local/share/ca-certificates/
COPY harness-src/requirements.txt harness-src/constraints.txt /opt/harness-src/
RUN apt-get update \
    && apt-get install -y --no-install-recommends colmap python3 python3-venv ca-certificates \
    && update-ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && colmap help > /dev/null \
    && python3 -m venv /opt/venv \
    && /opt/venv/bin/pip install --no-cache-dir -c /opt/harness-src/constraints.txt \
       -r /opt/harness-src/requirements.txt

COPY harness-src /opt/harness-src
RUN pip install --no-cache-dir --no-deps /opt/harness-src \
    &&     python -c "import runners.registry, harness; print('colmap image ok')"
