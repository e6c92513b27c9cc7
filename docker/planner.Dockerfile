# graspd planner service. Build from the repository root:
#   docker build -f docker/planner.Dockerfile -t graspd-planner .
# Same command, ports and variables as the local demo (README): python -m services.planner.
FROM python:3.11-slim

# open3d needs libgomp and libusb at import time (scripts/system-deps.sh does the same locally).
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*

RUN useradd --create-home --uid 10001 graspd
WORKDIR /app
COPY pyproject.toml README.md ./
COPY services ./services
COPY clients/python ./clients/python
COPY benchmarks ./benchmarks
RUN pip install --no-cache-dir . && chown -R graspd /app
USER graspd

# Inside a container the service must listen beyond loopback for its neighbours to reach it.
ENV GRASPD_PLANNER_HOST=0.0.0.0 \
    GRASPD_PLANNER_GRPC_PORT=50052 \
    GRASPD_PLANNER_HTTP_PORT=8052
EXPOSE 50052 8052
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8052/readyz', timeout=2).status != 200)"
CMD ["python", "-m", "services.planner"]
