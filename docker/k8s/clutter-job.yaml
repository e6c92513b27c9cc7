# One clutter-removal run against the services above (not part of kustomization.yaml: a Job
# runs once; start it with `kubectl create -f docker/k8s/clutter-job.yaml`). The summary is the
# run's standard output (`kubectl logs job/graspd-clutter`); the records stay in the pod's
# emptyDir. Detection is dialled as dns:///graspd-detection:50051, so a client that turns on
# gRPC round_robin for it spreads the run's calls over every detection replica.
apiVersion: batch/v1
kind: Job
metadata:
  name: graspd-clutter
  labels:
    app.kubernetes.io/name: graspd-clutter
    app.kubernetes.io/part-of: graspd
    app.kubernetes.io/component: runner
spec:
  backoffLimit: 0
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: graspd-clutter
        app.kubernetes.io/part-of: graspd
        app.kubernetes.io/component: runner
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        seccompProfile:
          type: RuntimeDefault
      initContainers:
        # Wait until every service answers /readyz (the detection models take a while to load).
        - name: wait-for-services
          image: graspd-runner:0.1.0
          imagePullPolicy: IfNotPresent
          command:
            - python
            - -c
            - |
              import time, urllib.request
              for url in ("http://graspd-detection:8051/readyz", "http://graspd-planner:8052/readyz",
                          "http://graspd-robot:8053/readyz"):
                  while True:
                      try:
                          if urllib.request.urlopen(url, timeout=2).status == 200:
                              break
                      except OSError:
                          pass
                      print("waiting for", url, flush=True)
                      time.sleep(2)
          resources:
            requests:
              cpu: 50m
              memory: 64Mi
            limits:
              cpu: 200m
              memory: 128Mi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
      containers:
        - name: clutter
          image: graspd-runner:0.1.0
          imagePullPolicy: IfNotPresent
          args:
            - graspd
            - bench
            - clutter
            - --scenario
            - active
            - --rounds
            - "1"
            - --out
            - /app/runs/k8s
            - --detection
            - dns:///graspd-detection:50051
            - --planner
            - graspd-planner:50052
            - --robot
            - graspd-robot:50053
            - --json
          env:
            - name: GRASPD_ROBOT_TOKEN
              valueFrom:
                secretKeyRef:
                  name: graspd-robot-token
                  key: token
          volumeMounts:
            - name: runs
              mountPath: /app/runs
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
            limits:
              cpu: "1"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
      volumes:
        - name: runs
          emptyDir: {}
