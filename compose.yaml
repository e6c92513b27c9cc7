# The three graspd services and the clutter-removal runner: `docker compose up`.
# The same commands, ports and variables as `make demo` runs as local processes (docs/deployment.md).
# No Docker engine runs on the project's build machines: CI validates this file against the
# Compose Specification's JSON schema (scripts/static-checks.sh) but never starts it.
# Each image installs only its role (docker/*.Dockerfile); Kubernetes: docker/k8s/.
services:
  detection:
    build: { context: ., dockerfile: docker/detection.Dockerfile }
    ports: ["127.0.0.1:50051:50051", "127.0.0.1:8051:8051"]
    environment:
      GRASPD_DETECTION_THREADS: "0"
  planner:
    build: { context: ., dockerfile: docker/planner.Dockerfile }
    ports: ["127.0.0.1:50052:50052", "127.0.0.1:8052:8052"]
  robot:
    build: { context: ., dockerfile: docker/robot.Dockerfile }
    ports: ["127.0.0.1:50053:50053", "127.0.0.1:8053:8053"]
    # Beyond loopback the robot refuses to start without a token: GRASPD_ROBOT_TOKEN=... docker compose up
    environment:
      GRASPD_ROBOT_TOKEN: ${GRASPD_ROBOT_TOKEN:?set GRASPD_ROBOT_TOKEN}
  runner:
    build: { context: ., dockerfile: docker/runner.Dockerfile }
    depends_on:
      detection: { condition: service_healthy }
      planner: { condition: service_healthy }
      robot: { condition: service_healthy }
    volumes: ["./runs:/app/runs"]
    environment:
      GRASPD_ROBOT_TOKEN: ${GRASPD_ROBOT_TOKEN:?set GRASPD_ROBOT_TOKEN}
