# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test lint check bench clean

$(STAMP): pyproject.toml clients/python/pyproject.toml
	@bash scripts/system-deps.sh
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q -e ./clients/python -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/graspd demo

test: $(STAMP)
	@bash scripts/system-deps.sh --browser
	$(VENV)/bin/ruff check .
	$(VENV)/bin/python -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# Static checks of what no engine or cluster runs here: buf lint and breaking, hadolint,
# compose.yaml's schema, the Kubernetes manifests (the script installs its own tools).
check:
	PYTHON=$(PYTHON) VENV=$(VENV) bash scripts/static-checks.sh

bench: $(STAMP)
	$(VENV)/bin/python -m benchmarks.detection --cloud examples/scans/table_mug.pcd --num-samples 500 --json

clean:
	rm -rf $(VENV) .pytest_cache
