# `kubectl apply -k deploy/k8s` applies everything here; override the image per environment with
# `kustomize edit set image tryon=REGISTRY/tryon:TAG` or an overlay.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - deployment.yaml
  - service.yaml
  - pdb.yaml
