# The clutter-removal runner (a client of the three services). Build from the repository root:
#   docker build -f docker/runner.Dockerfile -t graspd-runner .
FROM python:3.11-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*
RUN useradd --create-home --uid 10001 graspd
WORKDIR /app
COPY pyproject.toml README.md ./
COPY services ./services
COPY clients/python ./clients/python
COPY benchmarks ./benchmarks
RUN pip install --no-cache-dir . && mkdir -p /app/runs && chown -R graspd /app
USER graspd
CMD ["graspd", "bench", "clutter", "--scenario", "active", "--rounds", "1", "--out", "runs/demo", \
     "--detection", "detection:50051", "--planner", "planner:50052", "--robot", "robot:50053"]
