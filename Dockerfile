# tryon-server image: a Debian bookworm build stage, and a slim runtime stage holding only the three
# binaries and their shared libraries. From the repo root:
#   docker build -t tryon:0.1.0 .
#   docker run --rm --stop-timeout 40 -p 50051:50051 -p 9464:9464 tryon:0.1.0 [--workers 4 ...]
# (--stop-timeout: the server drains running jobs for up to 30 s after SIGTERM.)
# Checked without a container engine by `ctest -L deploy` (tests/deploy/check_deploy.sh).

ARG DEBIAN_IMAGE=debian:bookworm-slim

# ---- build ------------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS build

# The dependency layer only changes when the script does, so code edits reuse it.
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*

COPY . /src
WORKDIR /src
RUN cmake -S . -B /src/build-image -G Ninja \
        -DCMAKE_BUILD_TYPE=Release \
        -DTRYON_BUILD_TESTS=OFF \
        -DTRYON_BUILD_BENCH=OFF \
    && cmake --build /src/build-image --target tryon-server tryon health_probe \
    && strip /src/build-image/tryon-server /src/build-image/tryon /src/build-image/health_probe

# ---- runtime ----------------------------------------------------------------------------------
FROM ${DEBIAN_IMAGE} AS runtime

COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime \
    && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh \
    && groupadd --system --gid 10001 tryon \
    && useradd --system --uid 10001 --gid tryon --home-dir /nonexistent --no-create-home \
        --shell /usr/sbin/nologin tryon

COPY --from=build /src/build-image/tryon-server /src/build-image/tryon /src/build-image/health_probe \
    /usr/local/bin/

USER 10001:10001
EXPOSE 50051 9464

# The server turns NOT_SERVING while it drains, so a draining container reports unhealthy.
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
    CMD ["health_probe", "--addr", "127.0.0.1:50051", "--service", "tryon.v1.Tryon"]

STOPSIGNAL SIGTERM
ENTRYPOINT ["tryon-server", "--listen", "0.0.0.0:50051", "--metrics-listen", "0.0.0.0:9464"]
CMD []
