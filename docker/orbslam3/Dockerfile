# ORB-SLAM3 through the pyorbslam3 wheel (PyPI), driven by the harness's own python child (runners/orbslam3*).
# The wheel links the GL/X11 client libraries (loaded, never used: no viewer, no display).
# Build with `harness build --system orbslam3`: the build context is this directory plus `harness-src/` (the
# harness package and requirements.txt) and `host-ca/` (the site's extra CA certificates), added by the builder.
# Needs the network for apt and PyPI. Few layers on purpose: the vfs storage driver copies the rootfs per layer.
ARG BASE_IMAGE=debian:bookworm
FROM ${BASE_IMAGE}

ARG PYORBSLAM3_VERSION=0.1.1
ARG HARNESS_SYSTEM=orbslam3
ARG HARNESS_UPSTREAM_REF=pyorbslam3==0.1.1
ARG HARNESS_VERSION=unknown
ARG HARNESS_SOURCE=packages
LABEL org.forest-slam-harness.system="${HARNESS_SYSTEM}" \
      org.forest-slam-harness.upstream-ref="${HARNESS_UPSTREAM_REF}" \
      org.forest-slam-harness.version="${HARNESS_VERSION}" \
      org.forest-slam-harness.source="${HARNESS_SOURCE}" \
      org.forest-slam-harness.python="/opt/venv/bin/python"
ENV DEBIAN_FRONTEND=noninteractive LANG=C.UTF-8 PYTHONUNBUFFERED=1 PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_CERT=/etc/ssl/certs/ca-certificates.crt PATH=/opt/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
CMD ["python", "-c", "import pyorbslam3; print(pyorbslam3.__file__)"]

COPY host-ca/ /usr/local/share/ca-certificates/
COPY harness-src/requirements.txt harness-src/constraints.txt /opt/harness-src/
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 python3-venv ca-certificates libgomp1 \
       libopengl0 libglx0 libgl1 libegl1 libsm6 libice6 libx11-6 libxext6 \
    && update-ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && python3 -m venv /opt/venv \
    && /opt/venv/bin/pip install --no-cache-dir -c /opt/harness-src/constraints.txt \
       "pyorbslam3==${PYORBSLAM3_VERSION}" -r /opt/harness-src/requirements.txt

# The harness itself (no dependencies: installed above), so the child runs exactly as with the local backend.
COPY harness-src /opt/harness-src
RUN pip install --no-cache-dir --no-deps /opt/harness-src \
    &&     python -c "import pyorbslam3, runners.registry, harness; print('orbslam3 image ok')"
