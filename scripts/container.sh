#!/usr/bin/env bash
# Builds the Dockerfile and runs the image on a machine without a Docker engine (as this project's
# machines are), then checks it like a user would:
#   1. the base image debian:bookworm-slim, made here once by `debootstrap --variant=minbase
#      bookworm` and committed locally under the name the Dockerfile uses (reused when present);
#   2. `buildah bud --isolation chroot --pull=never` of the Dockerfile -> localhost/mmst:latest;
#   3. a container of it (chroot isolation, host network) running mmst-server as its non-root user:
#      waits for health SERVING, calls PredictTrajectories with the image's own mmst-client,
#      scrapes /metrics, stops it with SIGTERM and checks it drained and exited 0.
# Prints the time of each step and the image size; with JSON=FILE also writes them there.
# Usage: scripts/container.sh [--recipe-digest]   Needs root (or a user namespace set up for buildah), buildah,
# debootstrap, curl (scripts/install-deps.sh). Env: MIRROR (default http://deb.debian.org/debian).
set -euo pipefail
cd "$(dirname "$0")/.."
# --recipe-digest: the SHA-256 of what the image is made from besides the project's code (the
# recipe), which scripts/test.sh compares with deploy/container.sha256.
if [[ "${1:-}" == "--recipe-digest" ]]; then
  cat Dockerfile .dockerignore scripts/install-deps.sh scripts/container.sh | sha256sum | cut -d' ' -f1
  exit 0
fi
mirror=${MIRROR:-http://deb.debian.org/debian}
base=docker.io/library/debian:bookworm-slim
image=localhost/mmst:latest
work=$(mktemp -d)
ctr=""
server_pid=""
cleanup() {
  [[ -n "$server_pid" ]] && kill -TERM "$server_pid" 2>/dev/null
  [[ -n "$ctr" ]] && buildah rm "$ctr" >/dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "container: FAIL: $*" >&2; exit 1; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
# wait_serving PORT LOG WHAT: asks health with the image's own client until SERVING; fails naming
# WHAT (and shows LOG) when the server exits first or is not SERVING after 600 tries.
wait_serving() {
  local port=$1 log=$2 what=$3 status=""
  for _ in $(seq 1 600); do
    status=$(buildah run --isolation chroot "$ctr" -- /usr/local/bin/mmst-client health --target "127.0.0.1:$port" \
             --deadline-ms 500 2>/dev/null || true)
    [[ "$status" == SERVING ]] && return 0
    kill -0 "$server_pid" 2>/dev/null || { cat "$log"; fail "$what exited"; }
    sleep 0.2
  done
  cat "$log"
  fail "$what never SERVING"
}
# server_on PORT: the server process itself, not the `buildah run` wrapping it (whose command line
# contains the same words).
server_on() { pgrep -f "^/usr/local/bin/mmst-server --host 127.0.0.1 --port $1" | head -1; }
command -v buildah >/dev/null && command -v debootstrap >/dev/null || fail "needs buildah and debootstrap"

t=$(now)
base_s=0
if ! buildah inspect --type image "$base" >/dev/null 2>&1; then
  echo "container: making $base with debootstrap --variant=minbase bookworm ($mirror)"
  debootstrap --variant=minbase bookworm "$work/rootfs" "$mirror" >"$work/debootstrap.log" 2>&1 \
    || { tail -20 "$work/debootstrap.log"; fail "debootstrap"; }
  rm -rf "$work/rootfs/var/cache/apt/archives/"*.deb "$work/rootfs/var/lib/apt/lists/"*
  tar -C "$work/rootfs" -cf "$work/rootfs.tar" .
  rm -rf "$work/rootfs"
  b=$(buildah from scratch)
  buildah add "$b" "$work/rootfs.tar" / >/dev/null
  buildah config --cmd /bin/bash --env PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin "$b"
  buildah commit --quiet "$b" "$base" >/dev/null
  buildah rm "$b" >/dev/null
  rm -f "$work/rootfs.tar"
  base_s=$(since "$t")
fi
echo "container: base image ready (${base_s} s)"

t=$(now)
buildah bud --isolation chroot --pull=never --layers -t "$image" -f Dockerfile . >"$work/bud.log" 2>&1 \
  || { tail -40 "$work/bud.log"; fail "buildah bud"; }
build_s=$(since "$t")
size=$(buildah inspect --type image --format '{{.Size}}' "$image" 2>/dev/null || echo 0)
[[ "$size" =~ ^[0-9]+$ && "$size" -gt 0 ]] || size=$(buildah images --noheading --format '{{.Size}}' "$image" | head -1)
echo "container: built $image in ${build_s} s, size $size"

# Run it: the image's user, entry point binaries and default model.
t=$(now)
ctr=$(buildah from --pull=never "$image")
user=$(buildah inspect --format '{{.OCIv1.Config.User}}' "$ctr")
[[ "$user" != "" && "$user" != "0" && "$user" != root* ]] || fail "image runs as root ($user)"
p=$(port)
m=$(port)
buildah run --isolation chroot "$ctr" -- /usr/local/bin/mmst-server --host 127.0.0.1 --port "$p" --metrics-port "$m" \
  >"$work/server.log" 2>&1 &
server_pid=$!
wait_serving "$p" "$work/server.log" "the server"
ready_s=$(since "$t")
buildah run --isolation chroot "$ctr" -- /usr/local/bin/mmst-client predict --target "127.0.0.1:$p" \
  --request /usr/local/share/mmst/examples/request.json --k 8 >"$work/answer.json" || fail "PredictTrajectories"
[[ $(grep -c '"probability"' "$work/answer.json") -eq 8 ]] || fail "not 8 trajectories: $(head -c 400 "$work/answer.json")"
curl -sf "http://127.0.0.1:$m/metrics" >"$work/metrics.txt" || fail "scrape /metrics"
grep -q '^mmst_trajectories_sampled_total{model="MMST",version="[^"]*",worker="0"} ' "$work/metrics.txt" \
  || fail "metrics lack trajectories"
grep -q 'mmst_requests_total{code="OK",method="PredictTrajectories",model="MMST",version="[^"]*"} 1' "$work/metrics.txt" \
  || fail "request not counted"
pid=$(server_on "$p")
[[ -n "$pid" ]] || fail "cannot find the server process"
[[ $(stat -c %u /proc/"$pid") -eq 10001 ]] || fail "the server does not run as uid 10001"
kill -TERM "$pid"
wait "$server_pid" && rc=0 || rc=$?
server_pid=""
[[ $rc -eq 0 ]] || { cat "$work/server.log"; fail "server exit code $rc after SIGTERM"; }
grep -q "stopped" "$work/server.log" || fail "no drain message"
echo "container: ran it: SERVING after ${ready_s} s, 8 trajectories, /metrics scraped, SIGTERM -> exit 0"

# Its model repository: both models listed and served, each answering the calls that name it.
p=$(port)
buildah run --isolation chroot "$ctr" -- /usr/local/bin/mmst-server --host 127.0.0.1 --port "$p" --metrics-port 0 \
  --model-repository /usr/local/share/mmst/models >"$work/repo.log" 2>&1 &
server_pid=$!
wait_serving "$p" "$work/repo.log" "the repository server"
buildah run --isolation chroot "$ctr" -- /usr/local/bin/mmst-client models --target "127.0.0.1:$p" >"$work/models.json" \
  || fail "ListModels"
[[ $(grep -c '"AVAILABLE"' "$work/models.json") -eq 2 ]] || fail "not two versions available: $(cat "$work/models.json")"
buildah run --isolation chroot "$ctr" -- /usr/local/bin/mmst-client predict --target "127.0.0.1:$p" --model-name mmst-faithful \
  --request /usr/local/share/mmst/examples/request.json --k 2 >"$work/faithful.json" || fail "a call naming mmst-faithful"
grep -q '"model_name": "mmst-faithful"' "$work/faithful.json" || fail "not answered by mmst-faithful"
pid=$(server_on "$p")
[[ -n "$pid" ]] || fail "cannot find the repository server process"
kill -TERM "$pid"
wait "$server_pid" || fail "repository server exit code after SIGTERM"
server_pid=""
echo "container: its model repository: 2 versions available, a call naming mmst-faithful answered by it"
if [[ -n "${JSON:-}" ]]; then
  printf '{"base_image_s": %s, "build_s": %s, "ready_s": %s, "image_size": "%s"}\n' "$base_s" "$build_s" "$ready_s" \
    "$size" >"$JSON"
fi
