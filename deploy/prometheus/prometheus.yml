# Prometheus configuration for the docker-compose stack (deploy/docker-compose.yml mounts this
# directory at /etc/prometheus). Relative paths below resolve against this file's directory, both
# in the container and for `promtool check config deploy/prometheus/prometheus.yml` in the repo.
global:
  scrape_interval: 15s
  scrape_timeout: 5s
  evaluation_interval: 15s
  external_labels:
    stack: tryon-compose

rule_files:
  - alerts.yml

scrape_configs:
  # tryon-server's prometheus-cpp exposer (--metrics-listen, default 0.0.0.0:9464).
  - job_name: tryon
    metrics_path: /metrics
    static_configs:
      - targets: ["tryon:9464"]

  - job_name: prometheus
    static_configs:
      - targets: ["localhost:9090"]
