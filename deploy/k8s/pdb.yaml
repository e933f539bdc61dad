# Keep at least one replica serving through voluntary disruptions (node drains, upgrades).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: tryon
  labels:
    app.kubernetes.io/name: tryon
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: tryon
