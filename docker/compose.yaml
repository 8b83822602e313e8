# Mien with Docker Compose, from the repository root:
#   docker compose -f docker/compose.yaml up -d                    # mien alone on port 8080
#   docker compose -f docker/compose.yaml --profile proxy up -d    # nginx in front, on port 80
#   MIEN_POSTGRES_PASSWORD=… docker compose -f docker/compose.yaml --profile scale up -d nginx-scale
#                          # PostgreSQL, three replicas and nginx in front of them, on port 80
# The proxy profile is the recommended way to expose one Mien to a network, the scale profile
# the way to run several (docs/operations.md, "Several replicas on PostgreSQL"). Naming
# nginx-scale starts it with what it depends on, and not the SQLite `mien` above.
name: mien

# What the three replicas of the scale profile share: the image, the options, the database.
x-replica: &replica
  profiles: ["scale"]
  image: mien:latest
  restart: unless-stopped
  environment: &replica-environment
    MIEN_THREADS: "64"
    MIEN_RENDER_WORKERS: "2"
    MIEN_SESSION_TTL: "30"
    MIEN_JOB_LEASE: "30"
    MIEN_DATABASE_POOL: "8"
    MIEN_API_KEY: "${MIEN_API_KEY:-}"
    MIEN_DATABASE: "postgresql://mien:${MIEN_POSTGRES_PASSWORD:-}@postgres:5432/mien"
  depends_on:
    postgres:
      condition: service_healthy
  healthcheck:
    test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/api/v1/health"]
    interval: 15s
    timeout: 3s
    start_period: 10s
    retries: 3
  stop_grace_period: 30s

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

  # --- the scale profile: PostgreSQL, three replicas, nginx in front of them ---------------------
  postgres:
    profiles: ["scale"]
    image: postgres:15-bookworm
    restart: unless-stopped
    environment:
      POSTGRES_USER: mien
      POSTGRES_DB: mien
      # Required for this profile: in an .env file next to this one, or the environment.
      POSTGRES_PASSWORD: "${MIEN_POSTGRES_PASSWORD:-}"  # (the image refuses to start without one)
    volumes:
      - mien-postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "mien", "-d", "mien"]
      interval: 5s
      timeout: 3s
      retries: 10
    stop_grace_period: 30s

  mien-1:
    <<: *replica
    environment:
      <<: *replica-environment
      MIEN_REPLICA: mien-1
  mien-2:
    <<: *replica
    environment:
      <<: *replica-environment
      MIEN_REPLICA: mien-2
  mien-3:
    <<: *replica
    environment:
      <<: *replica-environment
      MIEN_REPLICA: mien-3

  nginx-scale:
    profiles: ["scale"]
    image: nginx:1.22
    restart: unless-stopped
    depends_on:
      mien-1:
        condition: service_healthy
      mien-2:
        condition: service_healthy
      mien-3:
        condition: service_healthy
    volumes:
      - ./nginx/upstream-scale.conf:/etc/nginx/conf.d/00-upstream.conf:ro
      - ./nginx/mien.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "80:80"

volumes:
  mien-data:
  mien-postgres:
