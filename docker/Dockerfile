# pmstream-server image. Build from the repository root:
#   docker build -f docker/Dockerfile -t pmstream-server .
# Stage 1 builds with the project's own setup script; stage 2 keeps only the runtime libraries,
# the two server-side executables (pmstream-server, pmstream-build) and the browser viewer's
# files (the ones client/web/served-files.txt lists; the server shows the viewer at /).
FROM debian:12 AS build
WORKDIR /src
COPY . .
# setup.sh installs exactly the packages the build needs (as root here, so no sudo).
RUN apt-get update && scripts/setup.sh && rm -rf /var/lib/apt/lists/*
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DPM_BUILD_TESTS=OFF \
 && cmake --build /build -j"$(nproc)" --target pmstream-server pmstream-build \
 && strip /build/server/pmstream-server /build/server/pmstream-build
# setup.sh ran npm ci in client/web: keep the files the viewer needs (about 2 MB).
RUN mkdir -p /web && cd client/web \
 && grep -v '^#' served-files.txt | grep . | xargs cp --parents -t /web \
 && cp served-files.txt /web/

FROM debian:12-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libdraco7 libssl3 libstdc++6 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --no-create-home --shell /usr/sbin/nologin pmstream \
 && mkdir -p /models /cache && chown pmstream /cache
COPY --from=build /build/server/pmstream-server /build/server/pmstream-build /usr/local/bin/
COPY --from=build /web /usr/local/share/pmstream/web
USER pmstream
EXPOSE 8080
# Models are mounted at /models (read-only is fine); meshes are built into /cache.
ENTRYPOINT ["pmstream-server", "--models", "/models", "--cache", "/cache", "--listen", "0.0.0.0:8080", \
            "--web", "/usr/local/share/pmstream/web"]
# SIGTERM closes every stream with 1001 and exits 0 within a few seconds.
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=10s --timeout=3s \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q ok <&3"]
