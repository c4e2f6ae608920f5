# capture: build, test and runtime stages.
#   podman build --isolation=chroot --pull=never -f deploy/Dockerfile -t capture:dev .   (scripts/image.sh)
#   docker build -f deploy/Dockerfile -t capture:dev .
#
# Stage "build": Debian bookworm + the dependency script (scripts/deps.sh), Release build.
FROM docker.io/library/debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY scripts/deps.sh scripts/deps.sh
RUN scripts/deps.sh test && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake --preset dev -DCAPTURE_BUILD_BENCH=OFF && cmake --build --preset dev

# Stage "test": the suite, minus what a container build lacks (labels
# container, browser, fault, npm: namespaces, Chromium, tmpfs mounts, the npm registry at test time).
FROM build AS test
RUN ctest --preset dev -LE "container|browser|fault|npm" && touch /tests-passed

# Stage "runtime": only the runtime libraries, a non-root user, capture-server.
FROM docker.io/library/debian:bookworm-slim AS runtime
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libddsc0debian libspdlog1.10 libsqlite3-0 libpq5 liburdfdom-model3.0 libconsole-bridge1.0 \
      ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --home-dir /var/lib/capture --create-home capture
# The test stage must have passed for this image to build.
COPY --from=test /tests-passed /usr/share/capture/tests-passed
COPY --from=build /src/build/dev/server/capture-server /src/build/dev/client/capturectl /src/build/dev/client/capture-sim /usr/local/bin/
COPY deploy/cyclonedds-loopback.xml /etc/capture/cyclonedds.xml
COPY scenarios /usr/share/capture/scenarios
# robot.urdf_file falls back to this robot library (docs/spatial.md).
COPY robots /usr/share/capture/robots
USER capture
WORKDIR /var/lib/capture
VOLUME ["/var/lib/capture"]
EXPOSE 50051 50052
ENTRYPOINT ["/usr/local/bin/capture-server"]
CMD ["--listen", "0.0.0.0:50051", "--health-listen", "0.0.0.0:50052", "--data-dir", "/var/lib/capture/data", \
     "--dds-config", "/etc/capture/cyclonedds.xml", "--log-format", "json"]
