# tryon-server plus a Prometheus that scrapes it. From the repo root:
#   docker compose -f deploy/docker-compose.yml up --build
# gRPC on localhost:50051, metrics on localhost:9464/metrics, Prometheus UI on localhost:9090.
name: tryon

services:
  tryon:
    build:
      context: ..
      dockerfile: Dockerfile
    image: tryon:0.1.0
    environment:
      TRYON_WORKERS: "2"
      TRYON_QUEUE_SIZE: "32"
      TRYON_LOG_LEVEL: info
      TRYON_SHUTDOWN_GRACE_SECONDS: "30"
    ports:
      - "50051:50051"
      - "9464:9464"
    # The server drains for up to 30 s after SIGTERM; Compose's default is to SIGKILL after 10 s.
    stop_signal: SIGTERM
    stop_grace_period: 40s
    healthcheck:
      test: ["CMD", "health_probe", "--addr", "127.0.0.1:50051", "--service", "tryon.v1.Tryon"]
      interval: 10s
      timeout: 3s
      start_period: 10s
      retries: 3
    read_only: true
    tmpfs:
      - /tmp
    security_opt:
      - no-new-privileges:true
    restart: unless-stopped

  prometheus:
    # The same Prometheus release as Debian bookworm's promtool, which checks this configuration.
    image: prom/prometheus:v2.42.0
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --storage.tsdb.retention.time=7d
      - --web.enable-lifecycle
    volumes:
      - ./prometheus:/etc/prometheus:ro
      - prometheus-data:/prometheus
    ports:
      - "9090:9090"
    depends_on:
      - tryon
    restart: unless-stopped

volumes:
  prometheus-data:
