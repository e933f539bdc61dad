# deploy/k8s with TLS on the gRPC port: `kubectl apply -k deploy/k8s-tls`. The certificates are a
# Secret of type kubernetes.io/tls named tryon-tls (tls.crt, tls.key, and ca.crt for the probes and
# mutual TLS), mounted as files; make it first (deploy/README.md, "TLS"):
#   kubectl create secret generic tryon-tls --type=kubernetes.io/tls \
#     --from-file=tls.crt=deploy/certs/tls.crt --from-file=tls.key=deploy/certs/tls.key \
#     --from-file=ca.crt=deploy/certs/ca.crt
# The tenants' tokens are a second Secret, tryon-tokens, with the file `tokens` (deploy/README.md,
# "Tenants"):
#   kubectl create secret generic tryon-tokens --from-file=tokens=deploy/tokens/tokens
# Rotation: update that Secret in place (the same command with --dry-run=client -o yaml piped to
# `kubectl apply -f -`, or cert-manager). The kubelet swaps the mounted files and the server serves
# the new pair to new connections within seconds, without a restart or a dropped connection.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../k8s
patches:
  - path: deployment-tls.yaml
    target:
      kind: Deployment
      name: tryon
