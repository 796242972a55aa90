#!/usr/bin/env bash
# Start (or reuse) a private Docker engine for the harness and create the local Debian 12 base image.
#
# Idempotent: reruns reuse a running engine, an existing image and the cached debootstrap rootfs tarball.
#   HARNESS_DOCKER_DIR    state directory (default /tmp/harness-docker): socket, data-root, exec-root, pidfile, log
#   HARNESS_DOCKER_CACHE  where the base rootfs tarball is kept (default $HARNESS_DOCKER_DIR/cache)
#   HARNESS_BASE_IMAGE    tag of the base image, as the Dockerfiles' FROM names it (default debian:bookworm)
#   HARNESS_DEBIAN_MIRROR Debian mirror for debootstrap (default: the one in this machine's apt sources)
# On success the last line on stdout is `DOCKER_HOST=unix://...` (everything else goes to stderr), so
#   eval "export $(.ci/docker-engine.sh | tail -n1)"
# points the docker CLI and SDK at the engine. Stop it with: kill "$(cat "$HARNESS_DOCKER_DIR/dockerd.pid")".
set -euo pipefail

DIR="${HARNESS_DOCKER_DIR:-/tmp/harness-docker}"
CACHE="${HARNESS_DOCKER_CACHE:-$DIR/cache}"
BASE_IMAGE="${HARNESS_BASE_IMAGE:-debian:bookworm}"
SOCK="$DIR/docker.sock"
export DOCKER_HOST="unix://$SOCK"

log() { printf '[docker-engine] %s\n' "$*" >&2; }

need_pkgs=()
command -v dockerd >/dev/null 2>&1 || need_pkgs+=(docker.io)
command -v debootstrap >/dev/null 2>&1 || need_pkgs+=(debootstrap)
if [ "${#need_pkgs[@]}" -gt 0 ]; then
    if [ "$(id -u)" != 0 ]; then
        log "missing ${need_pkgs[*]} and not root: install them with apt-get (docker.io debootstrap)"; exit 3
    fi
    log "installing ${need_pkgs[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >&2
    apt-get install -y --no-install-recommends "${need_pkgs[@]}" >&2
fi
DOCKER_CLI="$(command -v docker)"

engine_up() { timeout 10 "$DOCKER_CLI" info >/dev/null 2>&1; }

# overlay2 when the kernel mounts an overlay whose upper layer lives where the engine keeps its data (no copy of
# the whole image per layer and container); vfs otherwise. HARNESS_DOCKER_STORAGE overrides the choice.
storage_driver() {
    local probe="$DIR/overlay-probe"
    rm -rf "$probe"; mkdir -p "$probe/lower" "$probe/upper" "$probe/work" "$probe/merged"
    if mount -t overlay overlay -o "lowerdir=$probe/lower,upperdir=$probe/upper,workdir=$probe/work" \
        "$probe/merged" 2>/dev/null; then
        umount "$probe/merged"; rm -rf "$probe"; echo overlay2
    else
        rm -rf "$probe"; log "overlay mounts fail under $DIR: falling back to vfs"; echo vfs
    fi
}

mkdir -p "$DIR" "$CACHE"
if engine_up; then
    log "engine already answering on $SOCK (storage driver $("$DOCKER_CLI" info --format '{{.Driver}}'))"
else
    if [ -f "$DIR/dockerd.pid" ] && kill -0 "$(cat "$DIR/dockerd.pid")" 2>/dev/null; then
        log "dockerd $(cat "$DIR/dockerd.pid") is running but not answering yet"
    else
        rm -f "$SOCK" "$DIR/dockerd.pid"
        DRIVER="${HARNESS_DOCKER_STORAGE:-$(storage_driver)}"
        log "starting dockerd with the $DRIVER storage driver (state in $DIR, log $DIR/dockerd.log)"
        # setsid: the daemon outlives this script and is not killed with the caller's process group.
        setsid dockerd \
            --storage-driver "$DRIVER" --iptables=false --ip6tables=false --bridge=none \
            --data-root "$DIR/data" --exec-root "$DIR/exec" \
            -H "unix://$SOCK" --pidfile "$DIR/dockerd.pid" \
            >"$DIR/dockerd.log" 2>&1 < /dev/null &
    fi
    for _ in $(seq 1 120); do
        engine_up && break
        sleep 0.5
    done
    if ! engine_up; then
        log "dockerd did not answer within 60 s; last log lines:"; tail -n 20 "$DIR/dockerd.log" >&2 || true
        exit 4
    fi
    log "engine up: $("$DOCKER_CLI" info --format 'server {{.ServerVersion}}, storage driver {{.Driver}}')"
fi

debian_mirror() {
    if [ -n "${HARNESS_DEBIAN_MIRROR:-}" ]; then echo "$HARNESS_DEBIAN_MIRROR"; return; fi
    local url=""
    # deb822 sources: the URIs of the stanza whose Suites include plain "bookworm".
    for f in /etc/apt/sources.list.d/*.sources; do
        [ -f "$f" ] || continue
        url="$(awk 'BEGIN{RS=""; FS="\n"} /Suites:[^\n]*bookworm( |$|\n)/ && !/security/ {
                   for (i=1;i<=NF;i++) if ($i ~ /^URIs:/) { sub(/^URIs:[ \t]*/, "", $i); split($i, a, " "); print a[1]; exit } }' "$f")"
        [ -n "$url" ] && break
    done
    if [ -z "$url" ] && [ -f /etc/apt/sources.list ]; then
        url="$(awk '$1=="deb" && $0 ~ / bookworm / && $0 !~ /security/ { for (i=2;i<=NF;i++) if ($i ~ /^https?:/) { print $i; exit } }' /etc/apt/sources.list)"
    fi
    echo "${url:-http://deb.debian.org/debian}"
}

if "$DOCKER_CLI" image inspect "$BASE_IMAGE" >/dev/null 2>&1; then
    log "base image $BASE_IMAGE present"
else
    TARBALL="$CACHE/bookworm-minbase-rootfs.tar"
    if [ ! -s "$TARBALL" ]; then
        MIRROR="$(debian_mirror)"
        ROOTFS="$CACHE/rootfs.tmp"
        rm -rf "$ROOTFS"
        log "debootstrap --variant=minbase bookworm from $MIRROR (a few minutes)"
        debootstrap --variant=minbase bookworm "$ROOTFS" "$MIRROR" >"$CACHE/debootstrap.log" 2>&1 || {
            log "debootstrap failed; see $CACHE/debootstrap.log"; tail -n 20 "$CACHE/debootstrap.log" >&2; exit 5; }
        # Same apt sources as the Docker Hub image, and an apt cache that does not grow the layers.
        printf 'deb %s bookworm main\ndeb %s bookworm-updates main\n' "$MIRROR" "$MIRROR" > "$ROOTFS/etc/apt/sources.list"
        rm -rf "$ROOTFS/var/cache/apt/archives/"*.deb "$ROOTFS/var/lib/apt/lists/"*
        tar -C "$ROOTFS" --numeric-owner -cf "$TARBALL.tmp" .
        mv "$TARBALL.tmp" "$TARBALL"
        rm -rf "$ROOTFS"
    else
        log "reusing cached rootfs $TARBALL"
    fi
    log "importing $TARBALL as $BASE_IMAGE"
    "$DOCKER_CLI" import --change 'CMD ["bash"]' --change 'ENV LANG=C.UTF-8' "$TARBALL" "$BASE_IMAGE" >&2
fi

echo "DOCKER_HOST=$DOCKER_HOST"
