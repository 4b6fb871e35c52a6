# Multi-stage build of fgmcald on Debian 12. It cannot be built on the development
# machine (no Docker engine there), so it only reuses what CI proves: the project's
# own install-deps script, the release preset and the .deb that CPack makes.
FROM debian:12 AS build
WORKDIR /src
COPY . .
RUN bash tools/install-deps.sh \
 && cmake --preset release -DFGMCAL_BUILD_TESTS=OFF -DFGMCAL_BUILD_BENCH=OFF \
 && cmake --build --preset release \
 && cd build/release && cpack -G DEB

FROM debian:12-slim
COPY --from=build /src/build/release/fgmcal_*.deb /tmp/
RUN apt-get update \
 && apt-get install -y --no-install-recommends /tmp/fgmcal_*.deb \
 && rm -rf /var/lib/apt/lists/* /tmp/fgmcal_*.deb \
 && useradd --system --no-create-home fgmcald
USER fgmcald
# Mount the mission's cal files read-only at /var/lib/fgmcal/cal; the container listens on
# all interfaces inside its own network namespace, so publish the ports you need (-p).
EXPOSE 7601 9464
ENTRYPOINT ["/usr/bin/fgmcald", "--config", "/etc/fgmcald/fgmcald.toml", \
            "--output", "tcp://0.0.0.0:7601", "--stats-file", ""]
