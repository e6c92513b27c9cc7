# graspd detection service: the SDK and the services' `detection` extra, nothing else.
# Build from the repository root:
#   docker build -f docker/detection.Dockerfile -t graspd-detection .
# Same command, ports and variables as the local processes (docs/deployment.md): python -m services.detection.
FROM python:3.11-slim

# open3d needs libgomp and libusb at import time (scripts/system-deps.sh does the same locally).
# Not pinned (DL3008): the base image fixes the Debian release, and the archive keeps only a
# release's newest point version, so a pinned one stops installing at its next update.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends libgomp1 libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*

# Only what the install needs (docker/detection.Dockerfile.dockerignore keeps the rest out of
# the context); the packages install into site-packages and run from there.
COPY clients/python /src/clients/python
COPY pyproject.toml README.md /src/
COPY services /src/services
RUN pip install --no-cache-dir /src/clients/python '/src[detection]' && rm -rf /src

RUN useradd --create-home --uid 10001 graspd
WORKDIR /home/graspd
# Numeric, so that Kubernetes' runAsNonRoot can check it (docker/k8s/).
USER 10001

# Inside a container the service must listen beyond loopback for its neighbours to reach it.
ENV GRASPD_DETECTION_HOST=0.0.0.0 \
    GRASPD_DETECTION_GRPC_PORT=50051 \
    GRASPD_DETECTION_HTTP_PORT=8051
EXPOSE 50051 8051
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8051/readyz', timeout=2).status != 200)"]
CMD ["python", "-m", "services.detection"]
