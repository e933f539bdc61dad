# tryon-server on Kubernetes. Apply with `kubectl apply -k deploy/k8s` (or -f on each file).
# Image: build it from the repo root with `docker build -t tryon:0.1.0 .` and push it to a registry
# the cluster can pull from; then set `image:` below (or `images:` in kustomization.yaml).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: tryon
  labels:
    app.kubernetes.io/name: tryon
    app.kubernetes.io/component: server
spec:
  # Scale on queue depth (see deploy/README.md); each replica runs TRYON_WORKERS jobs at a time.
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: tryon
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: tryon
        app.kubernetes.io/component: server
      annotations:
        # For Prometheus' kubernetes_sd pod-annotation relabelling convention.
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      # On SIGTERM the server turns health NOT_SERVING, stops admitting, and drains running jobs for
      # up to 30 s before it exits 0. The pod gets the 5 s preStop pause + 30 s drain + 10 s margin
      # before the kubelet sends SIGKILL.
      terminationGracePeriodSeconds: 45
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: tryon
          image: tryon:0.1.0
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT is `tryon-server --listen 0.0.0.0:50051 --metrics-listen
          # 0.0.0.0:9464`; everything else comes from the environment.
          env:
            # Keep TRYON_WORKERS equal to the CPU request: one job per core.
            - name: TRYON_WORKERS
              value: "2"
            - name: TRYON_QUEUE_SIZE
              value: "32"
            - name: TRYON_LOG_LEVEL
              value: info
            # Byte-bounded LRU caches (decoded assets; prefactored solver systems). Their sum must
            # leave room in the memory limit for TRYON_WORKERS jobs running at once.
            - name: TRYON_ASSET_CACHE_MB
              value: "1024"
            - name: TRYON_SOLVER_CACHE_MB
              value: "2048"
            # How long running jobs get after SIGTERM; terminationGracePeriodSeconds must stay above
            # this plus the preStop pause.
            - name: TRYON_SHUTDOWN_GRACE_SECONDS
              value: "30"
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # Native gRPC probes (Kubernetes >= 1.24) call grpc.health.v1.Health/Check.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc:
              port: 50051
              service: tryon.v1.Tryon
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            preStop:
              # Give endpoints and load balancers time to drop the pod before the server stops
              # admitting work, so that no new call lands on a draining replica.
              exec:
                command: ["sleep", "5"]
          resources:
            # requests == limits: Guaranteed QoS, so geometry jobs are neither throttled below two
            # cores nor the first to be evicted. 6 GiB = 3 GiB of caches (above) + room for two
            # large jobs (a 400k-face transfer holds several sparse factorizations).
            requests:
              cpu: "2"
              memory: 6Gi
            limits:
              cpu: "2"
              memory: 6Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 1Gi
