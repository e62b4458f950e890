# syntax=docker/dockerfile:1
# Multi-stage image on Debian 12. Build: docker build -t mmst . (or buildah bud; see deploy/README.md).
# Today the image carries the `mmst` tool; the server binary and the default model join it with the
# service issue.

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
      libtorch1.13 libopenblas0-openmp libtcmalloc-minimal4 libabsl20220623 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --no-create-home mmst
COPY --from=build /build/bin/mmst /usr/local/bin/mmst
USER mmst
ENTRYPOINT ["/usr/local/bin/mmst"]
CMD ["info", "--preset", "cpu"]
