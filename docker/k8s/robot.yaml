# graspd robot: one simulated Baxter, so exactly one replica, and a rollout that stops the old
# pod before the new one starts (Recreate): its scene and driver session live in the process.
# It listens beyond loopback, so it refuses to start without a bearer token: create the Secret
# first (docs/deployment.md),
#   kubectl create secret generic graspd-robot-token --from-literal=token="$(openssl rand -hex 32)"
# Memory (docs/reliability.md, results/reliability/limits_robot.json): idle 361 MiB, peak
# 723 MiB over 100 requests at the schema's limits (its heaviest calls take about 360 MiB
# above the loaded service). The request is that peak; the limit adds 256 MiB of request bodies
# in flight decoded a few times over.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: graspd-robot
  labels:
    app.kubernetes.io/name: graspd-robot
    app.kubernetes.io/part-of: graspd
    app.kubernetes.io/component: robot
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: graspd-robot
  template:
    metadata:
      labels:
        app.kubernetes.io/name: graspd-robot
        app.kubernetes.io/part-of: graspd
        app.kubernetes.io/component: robot
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: robot
          image: graspd-robot:0.1.0
          imagePullPolicy: IfNotPresent
          ports:
            - name: grpc
              containerPort: 50053
            - name: http
              containerPort: 8053
          env:
            - name: GRASPD_ROBOT_TOKEN
              valueFrom:
                secretKeyRef:
                  name: graspd-robot-token
                  key: token
            - name: GRASPD_ROBOT_SHUTDOWN_DELAY_S
              value: "5"
            - name: OMP_NUM_THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: robot
                  resource: limits.cpu
                  divisor: "1"
          resources:
            requests:
              cpu: "1"
              memory: 768Mi
            limits:
              cpu: "2"
              memory: 1536Mi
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
  name: graspd-robot
  labels:
    app.kubernetes.io/name: graspd-robot
    app.kubernetes.io/part-of: graspd
    app.kubernetes.io/component: robot
spec:
  selector:
    app.kubernetes.io/name: graspd-robot
  ports:
    - name: grpc
      port: 50053
      targetPort: grpc
      appProtocol: grpc
    - name: http
      port: 8053
      targetPort: http
      appProtocol: http
