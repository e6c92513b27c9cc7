# graspd detection: two replicas behind a headless Service. The Service has no cluster IP, so
# the DNS name graspd-detection resolves to every ready pod, and a gRPC client that dials
# dns:///graspd-detection:50051 with the round_robin policy spreads its calls over them (the
# client-side round-robin benchmarks/load.py measures). Scale out with
#   kubectl scale deployment/graspd-detection --replicas=N
# Memory (docs/reliability.md, results/reliability/): idle 806 MiB with the models loaded,
# 1,271 MiB under a steady mix of heavy and light clients (soak_detection_light.json), peak
# 2,057 MiB over 300 requests at the schema's limits (limits_detection_final.json). The request
# is the steady figure; the limit is what the settings below allow, so the kernel never kills a
# call the service itself admits: idle + (1 regular + 1 light slot) x 2048 MiB budgets + 256 MiB
# of request bodies in flight decoded a few times over, about 5.7 GiB.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: graspd-detection
  labels:
    app.kubernetes.io/name: graspd-detection
    app.kubernetes.io/part-of: graspd
    app.kubernetes.io/component: detection
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: graspd-detection
  template:
    metadata:
      labels:
        app.kubernetes.io/name: graspd-detection
        app.kubernetes.io/part-of: graspd
        app.kubernetes.io/component: detection
    spec:
      # Past the service's own drain: 5 s NOT_SERVING, then 10 s for calls in flight.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: detection
          image: graspd-detection:0.1.0
          imagePullPolicy: IfNotPresent
          ports:
            - name: grpc
              containerPort: 50051
            - name: http
              containerPort: 8051
          env:
            # One detection uses every thread it is given: as many as the CPU limit, not the
            # node's cores (the default, 0, counts the node's).
            - name: GRASPD_DETECTION_THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: detection
                  resource: limits.cpu
                  divisor: "1"
            - name: OMP_NUM_THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: detection
                  resource: limits.cpu
                  divisor: "1"
            # The budgets the memory limit is sized for (the defaults, written out).
            - name: GRASPD_DETECTION_MAX_CONCURRENT
              value: "1"
            - name: GRASPD_DETECTION_LIGHT_SLOTS
              value: "1"
            - name: GRASPD_DETECTION_MAX_REQUEST_MEMORY_MB
              value: "2048"
            - name: GRASPD_DETECTION_MAX_IN_FLIGHT_MB
              value: "256"
            # Time for the endpoints and the clients' resolvers to drop a terminating pod.
            - name: GRASPD_DETECTION_SHUTDOWN_DELAY_S
              value: "5"
          resources:
            requests:
              cpu: "2"
              memory: 1536Mi
            limits:
              cpu: "2"
              memory: 6Gi
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          # /healthz answers as soon as the HTTP server runs (before the models load); a long
          # timeout and threshold, because a detection keeps every core busy.
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 6
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
---
apiVersion: v1
kind: Service
metadata:
  name: graspd-detection
  labels:
    app.kubernetes.io/name: graspd-detection
    app.kubernetes.io/part-of: graspd
    app.kubernetes.io/component: detection
spec:
  # Headless: DNS answers with the ready pods' addresses, for client-side round-robin.
  clusterIP: None
  selector:
    app.kubernetes.io/name: graspd-detection
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
    - name: http
      port: 8051
      targetPort: http
      appProtocol: http
