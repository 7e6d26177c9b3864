# syntax=docker/dockerfile:1
# grainfrac server and worker in one image. Build from the repository root:
#   docker build -f deploy/docker/Dockerfile -t grainfrac:latest .

# --- build stage: the two release binaries -------------------------------------------------
FROM rust:1.95-bookworm AS build
RUN apt-get update \
 && apt-get install -y --no-install-recommends libhdf5-dev pkg-config \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# Optional: build for newer CPUs, e.g. --build-arg TARGET_CPU=x86-64-v3 (AVX2, FMA: the same
# results, faster; the binaries then refuse to start on a CPU without those instructions, and
# the build machine needs them too). Empty: every x86-64 CPU.
ARG TARGET_CPU=""
RUN if [ -n "$TARGET_CPU" ]; then export RUSTFLAGS="-C target-cpu=$TARGET_CPU"; fi \
 && cargo build --release --locked -p grainfrac-server -p grainfrac-worker

# --- runtime stage: binaries, the HDF5 runtime and tini; runs as an unprivileged user --------
FROM debian:bookworm-slim AS runtime
RUN apt-get update \
 && apt-get install -y --no-install-recommends libhdf5-103-1 tini \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/grainfrac --create-home grainfrac
COPY --from=build /src/target/release/grainfrac-server /src/target/release/grainfrac-worker /usr/local/bin/
COPY --from=build /src/scenes /usr/share/grainfrac/scenes
USER 10001:10001
WORKDIR /var/lib/grainfrac
VOLUME ["/var/lib/grainfrac"]
EXPOSE 8080
# tini forwards SIGTERM to the binary (graceful drain) and reaps zombies.
ENTRYPOINT ["tini", "--"]
CMD ["grainfrac-server", "--db", "/var/lib/grainfrac/grainfrac.sqlite", "--listen", "0.0.0.0:8080"]
