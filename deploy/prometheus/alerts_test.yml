# Unit tests for alerts.yml: `promtool test rules deploy/prometheus/alerts_test.yml`.
# Each alert must fire on a synthetic series that breaks its threshold and stay silent otherwise.
rule_files:
  - alerts.yml

evaluation_interval: 1m

tests:
  - name: scrape target down
    interval: 1m
    input_series:
      - series: 'up{job="tryon", instance="tryon:9464"}'
        values: "1 1 0x10"
      - series: 'up{job="tryon", instance="tryon-2:9464"}'
        values: "1x12"
    alert_rule_test:
      - eval_time: 3m
        alertname: TryonDown
        exp_alerts: []
      - eval_time: 5m
        alertname: TryonDown
        exp_alerts:
          - exp_labels:
              job: tryon
              instance: tryon:9464
              severity: critical
            exp_annotations:
              summary: "tryon metrics endpoint tryon:9464 is down"
              description: "Prometheus has not scraped tryon:9464 for 2 minutes."

  - name: queue backlog
    interval: 1m
    input_series:
      - series: 'tryon_workers{job="tryon", instance="a:9464"}'
        values: "2x30"
      - series: 'tryon_workers{job="tryon", instance="b:9464"}'
        values: "2x30"
      - series: 'tryon_queue_depth{job="tryon", instance="a:9464"}'
        values: "20x30"
      # Dipped to 3 a minute in: the 10-minute minimum is still low, no backlog yet.
      - series: 'tryon_queue_depth{job="tryon", instance="b:9464"}'
        values: "20 3 20x28"
    alert_rule_test:
      - eval_time: 4m
        alertname: TryonQueueBacklog
        exp_alerts: []
      - eval_time: 8m
        alertname: TryonQueueBacklog
        exp_alerts:
          - exp_labels:
              job: tryon
              instance: a:9464
              severity: warning
            exp_annotations:
              summary: "tryon queue on a:9464 has stayed above twice its worker count"
              description: >-
                The job queue of a:9464 has held at least 20 jobs for 15 minutes; scale out before
                admission control starts answering RESOURCE_EXHAUSTED.

  - name: job outcomes
    interval: 1m
    input_series:
      # transfer: 10 of 100 jobs a minute fail with INTERNAL -> 10% server-side errors.
      - series: 'tryon_jobs_total{job="tryon", instance="a:9464", type="transfer", code="OK"}'
        values: "0+90x30"
      - series: 'tryon_jobs_total{job="tryon", instance="a:9464", type="transfer", code="INTERNAL"}'
        values: "0+10x30"
      # fitting: client errors do not count as server errors (1 in 151).
      - series: 'tryon_jobs_total{job="tryon", instance="a:9464", type="fitting", code="OK"}'
        values: "0+100x30"
      - series: 'tryon_jobs_total{job="tryon", instance="a:9464", type="fitting", code="UNKNOWN"}'
        values: "0+1x30"
      - series: 'tryon_jobs_total{job="tryon", instance="a:9464", type="fitting", code="INVALID_ARGUMENT"}'
        values: "0+50x30"
      - series: 'tryon_rpc_rejected_total{job="tryon", instance="a:9464", method="Submit", code="RESOURCE_EXHAUSTED"}'
        values: "0+60x30"
      - series: 'tryon_rpc_rejected_total{job="tryon", instance="a:9464", method="Run", code="INVALID_ARGUMENT"}'
        values: "0+40x30"
      # Uploads refused for other reasons are not jobs.
      - series: 'tryon_rpc_rejected_total{job="tryon", instance="a:9464", method="PutAsset", code="RESOURCE_EXHAUSTED"}'
        values: "0+500x30"
    alert_rule_test:
      - eval_time: 8m
        alertname: TryonJobErrorRateHigh
        exp_alerts: []
      - eval_time: 15m
        alertname: TryonJobErrorRateHigh
        exp_alerts:
          - exp_labels:
              type: transfer
              severity: critical
            exp_annotations:
              summary: "transfer jobs fail on the server side (10%)"
              description: >-
                More than 5% of transfer jobs ended with INTERNAL, UNKNOWN, DATA_LOSS or
                UNAVAILABLE over the last 10 minutes. Check the server logs by job id.
      # 60 of 100 + 151 finished + 100 refused job requests a minute are refused for a full queue.
      - eval_time: 15m
        alertname: TryonJobsRejected
        exp_alerts:
          - exp_labels:
              severity: warning
            exp_annotations:
              summary: "tryon rejects 17.09% of jobs with RESOURCE_EXHAUSTED"
              description: "The job queues are full; add replicas or raise TRYON_QUEUE_SIZE / TRYON_WORKERS."

  - name: job latency
    interval: 1m
    input_series:
      # transfer: every job takes between 120 s and 300 s -> p95 interpolates to 291 s.
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="transfer", le="10"}'
        values: "0x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="transfer", le="120"}'
        values: "0x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="transfer", le="300"}'
        values: "0+10x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="transfer", le="+Inf"}'
        values: "0+10x30"
      # fitting: every job is under 10 s.
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="fitting", le="10"}'
        values: "0+10x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="fitting", le="120"}'
        values: "0+10x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="fitting", le="300"}'
        values: "0+10x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="fitting", le="+Inf"}'
        values: "0+10x30"
    alert_rule_test:
      - eval_time: 10m
        alertname: TryonJobLatencyHigh
        exp_alerts: []
      - eval_time: 20m
        alertname: TryonJobLatencyHigh
        exp_alerts:
          - exp_labels:
              type: transfer
              severity: warning
            exp_annotations:
              summary: "p95 duration of transfer jobs is 4m 51s"
              description: "95th percentile job duration of transfer has been above 2 minutes for 15 minutes."

  - name: healthy server raises nothing
    interval: 1m
    input_series:
      - series: 'up{job="tryon", instance="a:9464"}'
        values: "1x30"
      - series: 'tryon_workers{job="tryon", instance="a:9464"}'
        values: "2x30"
      - series: 'tryon_queue_depth{job="tryon", instance="a:9464"}'
        values: "0 2 1 0 4 0x25"
      - series: 'tryon_rpc_rejected_total{job="tryon", instance="a:9464", method="Run", code="RESOURCE_EXHAUSTED"}'
        values: "0+1x30"
      - series: 'tryon_jobs_total{job="tryon", instance="a:9464", type="transfer", code="OK"}'
        values: "0+100x30"
      - series: 'tryon_jobs_total{job="tryon", instance="a:9464", type="transfer", code="INVALID_ARGUMENT"}'
        values: "0+20x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="transfer", le="120"}'
        values: "0+100x30"
      - series: 'tryon_job_duration_seconds_bucket{job="tryon", instance="a:9464", type="transfer", le="+Inf"}'
        values: "0+100x30"
    alert_rule_test:
      - {eval_time: 25m, alertname: TryonDown, exp_alerts: []}
      - {eval_time: 25m, alertname: TryonQueueBacklog, exp_alerts: []}
      - {eval_time: 25m, alertname: TryonJobErrorRateHigh, exp_alerts: []}
      - {eval_time: 25m, alertname: TryonJobsRejected, exp_alerts: []}
      - {eval_time: 25m, alertname: TryonJobLatencyHigh, exp_alerts: []}
