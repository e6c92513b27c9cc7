# The clutter-removal runner, a client of the three services: the SDK alone (protobuf, grpcio,
# httpx, numpy), no services package. Build from the repository root:
#   docker build -f docker/runner.Dockerfile -t graspd-runner .
FROM python:3.11-slim

# docker/runner.Dockerfile.dockerignore keeps everything but the SDK out of the context.
COPY clients/python /src/clients/python
RUN pip install --no-cache-dir /src/clients/python && rm -rf /src

RUN useradd --create-home --uid 10001 graspd \
    && mkdir -p /app/runs && chown 10001 /app/runs
WORKDIR /app
# Numeric, so that Kubernetes' runAsNonRoot can check it (docker/k8s/).
USER 10001
CMD ["graspd", "bench", "clutter", "--scenario", "active", "--rounds", "1", "--out", "runs/demo", \
     "--detection", "detection:50051", "--planner", "planner:50052", "--robot", "robot:50053"]
