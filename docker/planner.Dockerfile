# graspd planner service: the SDK and the services' `planner` extra, nothing else.
# Build from the repository root:
#   docker build -f docker/planner.Dockerfile -t graspd-planner .
# Same command, ports and variables as the local processes (docs/deployment.md): python -m services.planner.
# The planner needs no system library beyond the base image (no open3d, no torch).
FROM python:3.11-slim

# Only what the install needs (docker/planner.Dockerfile.dockerignore keeps the rest out of
# the context); the packages install into site-packages and run from there.
COPY clients/python /src/clients/python
COPY pyproject.toml README.md /src/
COPY services /src/services
RUN pip install --no-cache-dir /src/clients/python '/src[planner]' && rm -rf /src

RUN useradd --create-home --uid 10001 graspd
WORKDIR /home/graspd
# Numeric, so that Kubernetes' runAsNonRoot can check it (docker/k8s/).
USER 10001

# Inside a container the service must listen beyond loopback for its neighbours to reach it.
ENV GRASPD_PLANNER_HOST=0.0.0.0 \
    GRASPD_PLANNER_GRPC_PORT=50052 \
    GRASPD_PLANNER_HTTP_PORT=8052
EXPOSE 50052 8052
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8052/readyz', timeout=2).status != 200)"]
CMD ["python", "-m", "services.planner"]
