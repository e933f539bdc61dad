# TLS on tryon's gRPC port, on top of docker-compose.yml. Make the certificates first (test ones:
# deploy/README.md, "TLS"), into deploy/certs: ca.crt, tls.crt, tls.key. From the repo root:
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.tls.yml up --build
# Clients then dial localhost:50051 with `--tls --ca deploy/certs/ca.crt`. The metrics port stays
# plaintext HTTP: Prometheus scrapes it on the Compose network.
# Tenants: deploy/tokens/tokens holds one 'TENANT SHA256_OF_TOKEN' line per shop (deploy/README.md,
# "Tenants"); clients send their token with --token-file FILE or TRYON_TOKEN. Health stays open,
# so the healthcheck needs none.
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
      # Bearer tokens per tenant; edits to the file apply within a second, no restart.
      TRYON_AUTH_TOKENS: /tokens/tokens
      TRYON_TENANT_MAX_QUEUED: "16"
      TRYON_TENANT_MAX_RUNNING: "2"
    volumes:
      - ./certs:/certs:ro
      - ./tokens:/tokens:ro
    healthcheck:
      test: ["CMD", "health_probe", "--addr", "127.0.0.1:50051", "--service", "tryon.v1.Tryon",
             "--tls", "--ca", "/certs/ca.crt"]
