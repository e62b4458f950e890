# syntax=docker/dockerfile:1
# Multi-stage image on Debian 12. Build: docker build -t mmst . (or buildah bud; see deploy/README.md).
# The image carries mmst-server (the entry point), mmst-client, mmst-load, the mmst tool and the
# default model.

FROM debian:bookworm-slim AS build
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMMST_BUILD_TESTS=OFF -DMMST_BUILD_BENCH=OFF \
 && cmake --build /build -j2

FROM debian:bookworm-slim AS runtime
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libtorch1.13 libopenblas0-openmp libtcmalloc-minimal4 libabsl20220623 libgrpc++1.51 libprotobuf32 \
      libprometheus-cpp-core1.0 libopencv-imgproc406 libopencv-imgcodecs406 libpugixml1v5 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --no-create-home mmst
COPY --from=build /build/bin/mmst /build/bin/mmst-server /build/bin/mmst-client /build/bin/mmst-load /usr/local/bin/
COPY model/weights/mmst-cpu.mmst /usr/local/share/mmst/mmst-cpu.mmst
USER mmst
EXPOSE 50051 9090
ENTRYPOINT ["/usr/local/bin/mmst-server"]
CMD ["--port", "50051", "--metrics-port", "9090"]
