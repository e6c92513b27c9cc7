# graspd robot service: the SDK and the services' `robot` extra, nothing else.
# Build from the repository root:
#   docker build -f docker/robot.Dockerfile -t graspd-robot .
# Same command, ports and variables as the local processes (docs/deployment.md): python -m services.robot.
FROM python:3.11-slim

# open3d needs libgomp and libusb at import time (scripts/system-deps.sh does the same locally).
# Not pinned (DL3008): the base image fixes the Debian release, and the archive keeps only a
# release's newest point version, so a pinned one stops installing at its next update.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*

# Only what the install needs (docker/robot.Dockerfile.dockerignore keeps the rest out of
# the context); the packages install into site-packages and run from there.
COPY clients/python /src/clients/python
COPY pyproject.toml README.md /src/
COPY services /src/services
RUN pip install --no-cache-dir /src/clients/python '/src[robot]' && rm -rf /src

RUN useradd --create-home --uid 10001 graspd
WORKDIR /home/graspd
# Numeric, so that Kubernetes' runAsNonRoot can check it (docker/k8s/).
USER 10001

# Inside a container the service must listen beyond loopback for its neighbours to reach it.
ENV GRASPD_ROBOT_HOST=0.0.0.0 \
    GRASPD_ROBOT_GRPC_PORT=50053 \
    GRASPD_ROBOT_HTTP_PORT=8053
EXPOSE 50053 8053
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8053/readyz', timeout=2).status != 200)"]
CMD ["python", "-m", "services.robot"]
