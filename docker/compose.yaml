# Mien with Docker Compose, from the repository root:
#   docker compose -f docker/compose.yaml up -d                    # mien alone on port 8080
#   docker compose -f docker/compose.yaml --profile proxy up -d    # nginx in front, on port 80
# The proxy profile is the recommended way to expose Mien to a network (docs/operations.md).
name: mien

services:
  mien:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: mien:latest
    restart: unless-stopped
    environment:
      MIEN_THREADS: "64"
      MIEN_RENDER_WORKERS: "2"
      MIEN_SESSION_TTL: "30"
      # Set MIEN_API_KEY (e.g. in an .env file next to this one) to require a key for new sessions.
      MIEN_API_KEY: "${MIEN_API_KEY:-}"
    volumes:
      - mien-data:/data
    ports:
      - "127.0.0.1:8080:8080"  # loopback only: put the proxy profile in front for a network
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/api/v1/health"]
      interval: 15s
      timeout: 3s
      start_period: 10s
      retries: 3
    stop_grace_period: 30s

  nginx:
    profiles: ["proxy"]
    image: nginx:1.22
    restart: unless-stopped
    depends_on:
      mien:
        condition: service_healthy
    volumes:
      - ./nginx/upstream.conf:/etc/nginx/conf.d/00-upstream.conf:ro
      - ./nginx/mien.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "80:80"

volumes:
  mien-data:
