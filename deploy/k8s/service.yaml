# Two Services over the same pods:
#  - `tryon`: a ClusterIP for in-cluster clients behind a gRPC-aware proxy or service mesh, and
#    for Prometheus. A plain ClusterIP balances TCP connections, not calls: one HTTP/2 connection
#    sticks to one pod.
#  - `tryon-headless`: one DNS A record per ready pod, for clients that balance calls themselves
#    (gRPC target `dns:///tryon-headless.<namespace>.svc.cluster.local:50051` with the
#    round_robin load-balancing policy).
apiVersion: v1
kind: Service
metadata:
  name: tryon
  labels:
    app.kubernetes.io/name: tryon
    app.kubernetes.io/component: server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: tryon
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
      appProtocol: http
---
apiVersion: v1
kind: Service
metadata:
  name: tryon-headless
  labels:
    app.kubernetes.io/name: tryon
    app.kubernetes.io/component: server
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: tryon
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
