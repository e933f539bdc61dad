# TLS on tryon's gRPC port, on top of docker-compose.yml. Make the certificates first (test ones:
# deploy/README.md, "TLS"), into deploy/certs: ca.crt, tls.crt, tls.key. From the repo root:
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.tls.yml up --build
# Clients then dial localhost:50051 with `--tls --ca deploy/certs/ca.crt`. The metrics port stays
# plaintext HTTP: Prometheus scrapes it on the Compose network.
services:
  tryon:
    environment:
      TRYON_TLS_CERT: /certs/tls.crt
      TRYON_TLS_KEY: /certs/tls.key
      # Mutual TLS: clients must present a certificate signed by this CA (and the healthcheck
      # below then needs "--cert", "/certs/client.crt", "--key", "/certs/client.key").
      # TRYON_TLS_CLIENT_CA: /certs/ca.crt
      # Rotation: replace the files in ./certs; the server re-reads them every 5 s.
      TRYON_TLS_RELOAD_SECONDS: "5"
    volumes:
      - ./certs:/certs:ro
    healthcheck:
      test: ["CMD", "health_probe", "--addr", "127.0.0.1:50051", "--service", "tryon.v1.Tryon",
             "--tls", "--ca", "/certs/ca.crt"]
