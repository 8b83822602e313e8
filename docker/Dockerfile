# Mien: a multi-stage image on Debian 12. Build from the repository root:
#   docker build -f docker/Dockerfile -t mien .
# Both stages are scripts (docker/build-stage, docker/runtime-stage) that script/test runs too.

# --- build: the same script/bootstrap as the README's set-up, then a Release build ----------------
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN docker/build-stage --prefix /opt/mien

# --- runtime: runtime libraries, the binary, the head asset and the editor -----------------------
FROM debian:bookworm-slim
COPY --from=build /opt/mien /opt/mien
COPY docker/runtime-stage /usr/local/sbin/mien-runtime-stage
RUN /usr/local/sbin/mien-runtime-stage /opt/mien && rm /usr/local/sbin/mien-runtime-stage
ENV PATH=/opt/mien/bin:$PATH \
    MIEN_HOST=0.0.0.0 \
    MIEN_PORT=8080 \
    MIEN_DATA=/data
USER mien
VOLUME /data
EXPOSE 8080
HEALTHCHECK --interval=15s --timeout=3s --start-period=10s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/api/v1/health || exit 1
# SIGTERM (docker stop) lets requests in flight finish and closes the database cleanly.
STOPSIGNAL SIGTERM
CMD ["mien", "serve", "--host", "0.0.0.0", "--data", "/data"]
