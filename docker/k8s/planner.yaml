# graspd planner: stateless, one call at a time per process (the planner holds a lock).
# Memory (docs/reliability.md, results/reliability/limits_planner.json): idle 121 MiB, about
# 140 KB a grasp at peak; peak 2,161 MiB over 300 requests at the schema's limits. The request
# covers ordinary calls (hundreds of grasps, a tray's cloud); the limit is what the settings
# allow: idle + one 2048 MiB budget + 256 MiB of request bodies in flight decoded a few times
# over, about 2.9 GiB.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: graspd-planner
  labels:
    app.kubernetes.io/name: graspd-planner
    app.kubernetes.io/part-of: graspd
    app.kubernetes.io/component: planner
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: graspd-planner
  template:
    metadata:
      labels:
        app.kubernetes.io/name: graspd-planner
        app.kubernetes.io/part-of: graspd
        app.kubernetes.io/component: planner
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: planner
          image: graspd-planner:0.1.0
          imagePullPolicy: IfNotPresent
          ports:
            - name: grpc
              containerPort: 50052
            - name: http
              containerPort: 8052
          env:
            - name: GRASPD_PLANNER_MAX_REQUEST_MEMORY_MB
              value: "2048"
            - name: GRASPD_PLANNER_MAX_IN_FLIGHT_MB
              value: "256"
            - name: GRASPD_PLANNER_SHUTDOWN_DELAY_S
              value: "5"
            - name: OMP_NUM_THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: planner
                  resource: limits.cpu
                  divisor: "1"
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 3Gi
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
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
  name: graspd-planner
  labels:
    app.kubernetes.io/name: graspd-planner
    app.kubernetes.io/part-of: graspd
    app.kubernetes.io/component: planner
spec:
  selector:
    app.kubernetes.io/name: graspd-planner
  ports:
    - name: grpc
      port: 50052
      targetPort: grpc
      appProtocol: grpc
    - name: http
      port: 8052
      targetPort: http
      appProtocol: http
