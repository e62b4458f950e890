#!/usr/bin/env bash
# Installs every Debian 12 package this project needs to build, test and run.
# Idempotent: safe to run again; CI runs it on every submission.
# Usage: install-deps.sh [--build-only]   (--build-only: what building the service, client and tool
# needs, no test, simulator or deployment tools: the container's build stage)
set -euo pipefail

BUILD=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git openssl curl
  # model: LibTorch (CPU), a fast BLAS for it, tcmalloc (docs/DESIGN.md section 5)
  libtorch-dev libopenblas0-openmp libgoogle-perftools-dev
  # data-parallel training: the headers of Gloo, which LibTorch's c10d is built with
  libgloo-dev
  # config and CLI
  libabsl-dev nlohmann-json3-dev libcli11-dev zlib1g-dev
  # checkpoint identity: SHA-256
  libssl-dev
  # features and map sources: rasteriser, XML
  libopencv-imgproc-dev libopencv-imgcodecs-dev libpugixml-dev
  # the service: gRPC, Protobuf, Prometheus client
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler prometheus-cpp-dev
)
FULL=(
  # tests and benchmarks
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  # SUMO: the simulator, its tools and libsumo (benchmark data, real-output tests, mmst-sim)
  sumo sumo-tools python3 python3-matplotlib
  # the Python client (client/python): gRPC and Protobuf runtimes, numpy; its stubs come from
  # protoc's grpc_python_plugin (protobuf-compiler-grpc, above)
  python3-grpcio python3-protobuf python3-numpy
  # deployment checks: Prometheus (promtool, a real server in a test), manifest linting (yamllint;
  # deploy/check_manifests.py does the schema checks), building the image without a Docker engine
  # (procps: pgrep finds the server inside the container)
  prometheus yamllint buildah debootstrap procps
  # reliability: libFuzzer and the sanitizers (clang), fuzz/ and MMST_SANITIZE
  clang-14 libclang-rt-14-dev
)
PACKAGES=("${BUILD[@]}")
[[ "${1:-}" == "--build-only" ]] || PACKAGES+=("${FULL[@]}")

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all ${#PACKAGES[@]} packages present"
fi

# LibTorch links libblas.so.3 / liblapack.so.3 through Debian's alternatives. Pin them to the OpenMP
# build of OpenBLAS: the reference BLAS is ~40x slower, and the OpenMP build honours the per-thread
# thread count that LibTorch sets (the pthread build would spawn its own pool in every worker).
arch=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)
for lib in libblas.so.3 liblapack.so.3 libopenblas.so.0; do
  target="/usr/lib/${arch}/openblas-openmp/${lib}"
  if [[ -e "$target" ]] && update-alternatives --list "${lib}-${arch}" >/dev/null 2>&1; then
    $SUDO update-alternatives --quiet --set "${lib}-${arch}" "$target"
  fi
done
