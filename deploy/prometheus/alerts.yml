# Alerting rules for tryon-server. Checked with `promtool check rules` and unit-tested with
# `promtool test rules deploy/prometheus/alerts_test.yml` (ctest -L deploy).
#
# Metric contract (ARCHITECTURE.md section 6): tryon_jobs_total{type,code} counts finished jobs,
# `code` being the canonical gRPC status code name ("OK", "INVALID_ARGUMENT", "INTERNAL", ...);
# tryon_rpc_rejected_total{method,code} counts requests refused before a job existed (a full queue
# is RESOURCE_EXHAUSTED); tryon_job_duration_seconds{type} is a histogram; tryon_queue_depth and
# tryon_workers are gauges of queued jobs and worker threads.
# Thresholds are starting points: tune them to the queue size and workload of the deployment.
groups:
  - name: tryon
    rules:
      - alert: TryonDown
        expr: up{job="tryon"} == 0
        for: 2m
        labels:
          severity: critical
        annotations:
          summary: "tryon metrics endpoint {{ $labels.instance }} is down"
          description: "Prometheus has not scraped {{ $labels.instance }} for 2 minutes."

      # Jobs wait in the queue faster than the workers drain it: add replicas (or workers).
      - alert: TryonQueueBacklog
        expr: min_over_time(tryon_queue_depth[10m]) > 2 * tryon_workers
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "tryon queue on {{ $labels.instance }} has stayed above twice its worker count"
          description: >-
            The job queue of {{ $labels.instance }} has held at least {{ $value }} jobs for 15 minutes;
            scale out before admission control starts answering RESOURCE_EXHAUSTED.

      # Failures that are the server's fault (not bad input, not the caller's deadline or cancel).
      - alert: TryonJobErrorRateHigh
        expr: |
          sum by (type) (rate(tryon_jobs_total{code=~"INTERNAL|UNKNOWN|DATA_LOSS|UNAVAILABLE"}[5m]))
            /
          sum by (type) (rate(tryon_jobs_total[5m]))
            > 0.05
        for: 10m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.type }} jobs fail on the server side ({{ $value | humanizePercentage }})"
          description: >-
            More than 5% of {{ $labels.type }} jobs ended with INTERNAL, UNKNOWN, DATA_LOSS or
            UNAVAILABLE over the last 10 minutes. Check the server logs by job id.

      # Admission control is shedding load: the fleet is too small for the offered load.
      # Refused requests never become jobs, so they are counted in tryon_rpc_rejected_total.
      - alert: TryonJobsRejected
        expr: |
          sum(rate(tryon_rpc_rejected_total{method=~"Run|Submit", code="RESOURCE_EXHAUSTED"}[5m]))
            /
          (
            sum(rate(tryon_rpc_rejected_total{method=~"Run|Submit"}[5m]))
              + (sum(rate(tryon_jobs_total[5m])) or vector(0))
          )
            > 0.10
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "tryon rejects {{ $value | humanizePercentage }} of jobs with RESOURCE_EXHAUSTED"
          description: "The job queues are full; add replicas or raise TRYON_QUEUE_SIZE / TRYON_WORKERS."

      - alert: TryonJobLatencyHigh
        expr: |
          histogram_quantile(0.95, sum by (type, le) (rate(tryon_job_duration_seconds_bucket[10m])))
            > 120
        for: 15m
        labels:
          severity: warning
        annotations:
          summary: "p95 duration of {{ $labels.type }} jobs is {{ $value | humanizeDuration }}"
          description: "95th percentile job duration of {{ $labels.type }} has been above 2 minutes for 15 minutes."
