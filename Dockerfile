# syntax=docker/dockerfile:1
# The prediction service image, multi-stage on Debian 12:
#   build:   the -dev packages and the compiler (scripts/install-deps.sh --build-only), a Release
#            build of the server, the client tools and the mmst tool (no tests, no simulator);
#   runtime: only the runtime libraries, the binaries and the shipped default model, as a
#            non-root user. The entry point is mmst-server (gRPC 50051, /metrics 9090).
# Build: docker build -t mmst . | podman build -t mmst . | scripts/container.sh (buildah, no engine).
# Run:   docker run --rm -p 50051:50051 -p 9090:9090 mmst
#        docker run --rm mmst --help          (every flag; MMST_<FLAG> environment overrides)

FROM debian:bookworm-slim AS build
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh --build-only && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
# ccache in a build cache mount: a rebuild after a source change recompiles only what changed.
RUN --mount=type=cache,target=/root/.ccache \
    cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMMST_BUILD_TESTS=OFF -DMMST_BUILD_BENCH=OFF \
      -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
 && cmake --build /build -j"$(nproc)" --target mmst-server mmst-client mmst-load mmst \
 && strip /build/bin/mmst-server /build/bin/mmst-client /build/bin/mmst-load /build/bin/mmst

FROM debian:bookworm-slim AS runtime
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libtorch1.13 libopenblas0-openmp libtcmalloc-minimal4 libabsl20220623 libgrpc++1.51 libprotobuf32 \
      libprometheus-cpp-core1.0 libopencv-imgproc406 libopencv-imgcodecs406 libpugixml1v5 \
 && arch="$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)" \
 && for lib in libblas.so.3 liblapack.so.3; do \
      update-alternatives --set "$lib-$arch" "/usr/lib/$arch/openblas-openmp/$lib" || true; done \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 mmst && useradd --system --uid 10001 --gid 10001 --no-create-home mmst
COPY --from=build /build/bin/mmst-server /build/bin/mmst-client /build/bin/mmst-load /build/bin/mmst /usr/local/bin/
COPY model/weights/mmst-cpu.mmst /usr/local/share/mmst/mmst-cpu.mmst
# A model repository of the shipped model and the paper-faithful one (--model-repository
# /usr/local/share/mmst/models; the Kubernetes manifests seed their repository volume from it).
COPY model/weights/mmst-cpu.mmst /usr/local/share/mmst/models/mmst/1/mmst-cpu.mmst
COPY model/weights/mmst-cpu-faithful.mmst /usr/local/share/mmst/models/mmst-faithful/1/mmst-cpu-faithful.mmst
COPY deploy/models/repository.json /usr/local/share/mmst/models/repository.json
COPY client/examples/request.json /usr/local/share/mmst/examples/request.json
USER 10001:10001
EXPOSE 50051 9090
# Ready = the gRPC health service says SERVING (after model load and warm-up). Kubernetes uses its
# own gRPC probes (deploy/kubernetes/deployment.yaml).
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
  CMD ["/usr/local/bin/mmst-client", "health", "--target", "127.0.0.1:50051", "--deadline-ms", "1000"]
ENTRYPOINT ["/usr/local/bin/mmst-server"]
CMD ["--port", "50051", "--metrics-port", "9090"]
