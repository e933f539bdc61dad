# JSON patch of deploy/k8s/deployment.yaml: the tryon-tls Secret mounted at /etc/tryon/tls, the
# server pointed at it, and exec probes with health_probe --tls, since the kubelet's native gRPC
# probes cannot speak TLS. The server certificate must name 127.0.0.1 (the probes dial it) and the
# Service names clients dial (tryon, tryon.NAMESPACE.svc, ...).
- op: add
  path: /spec/template/spec/volumes/-
  value:
    name: tls
    secret:
      secretName: tryon-tls
      # Readable by the server's group only (fsGroup below), not by every user of the pod.
      defaultMode: 0440
# The tenants' token hashes (one 'TENANT SHA256_OF_TOKEN' line each), from the Secret tryon-tokens
# (deploy/README.md, "Tenants"); the server re-reads the file when the kubelet swaps it.
- op: add
  path: /spec/template/spec/volumes/-
  value:
    name: tokens
    secret:
      secretName: tryon-tokens
      defaultMode: 0440
- op: add
  path: /spec/template/spec/securityContext/fsGroup
  value: 10001
- op: add
  path: /spec/template/spec/containers/0/volumeMounts/-
  value:
    name: tls
    mountPath: /etc/tryon/tls
    readOnly: true
- op: add
  path: /spec/template/spec/containers/0/volumeMounts/-
  value:
    name: tokens
    mountPath: /etc/tryon/tokens
    readOnly: true
- op: add
  path: /spec/template/spec/containers/0/env/-
  value:
    name: TRYON_AUTH_TOKENS
    value: /etc/tryon/tokens/tokens
- op: add
  path: /spec/template/spec/containers/0/env/-
  value:
    name: TRYON_TENANT_MAX_QUEUED
    value: "16"
- op: add
  path: /spec/template/spec/containers/0/env/-
  value:
    name: TRYON_TENANT_MAX_RUNNING
    value: "2"
- op: add
  path: /spec/template/spec/containers/0/env/-
  value:
    name: TRYON_TLS_CERT
    value: /etc/tryon/tls/tls.crt
- op: add
  path: /spec/template/spec/containers/0/env/-
  value:
    name: TRYON_TLS_KEY
    value: /etc/tryon/tls/tls.key
# Mutual TLS: uncomment, and give the probes a client certificate (--cert FILE --key FILE).
# - op: add
#   path: /spec/template/spec/containers/0/env/-
#   value:
#     name: TRYON_TLS_CLIENT_CA
#     value: /etc/tryon/tls/ca.crt
- op: replace
  path: /spec/template/spec/containers/0/startupProbe
  value:
    exec:
      command: ["health_probe", "--addr", "127.0.0.1:50051", "--tls", "--ca", "/etc/tryon/tls/ca.crt"]
    periodSeconds: 2
    failureThreshold: 30
- op: replace
  path: /spec/template/spec/containers/0/readinessProbe
  value:
    exec:
      command: ["health_probe", "--addr", "127.0.0.1:50051", "--service", "tryon.v1.Tryon", "--tls",
                "--ca", "/etc/tryon/tls/ca.crt"]
    periodSeconds: 5
    timeoutSeconds: 3
    failureThreshold: 2
- op: replace
  path: /spec/template/spec/containers/0/livenessProbe
  value:
    exec:
      command: ["health_probe", "--addr", "127.0.0.1:50051", "--tls", "--ca", "/etc/tryon/tls/ca.crt"]
    periodSeconds: 10
    timeoutSeconds: 3
    failureThreshold: 3
