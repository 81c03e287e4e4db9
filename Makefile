# Every target sets up what it needs: a virtual environment built from pyproject.toml.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: venv run test test-long test-containers test-unit lint bench soak report docs clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(PY) -m autopilot sitl $(ARGS)

# The container part runs last, after the suite's own results: it needs podman, root and,
# on a machine's first run, a base image build (about a minute).
test: $(STAMP)
	bash scripts/install-test-deps.sh
	$(PY) -m pytest -q --durations=15 -m "not long" --ignore=tests/containers
	$(MAKE) --no-print-directory docs
	$(MAKE) --no-print-directory test-containers

# The learning campaigns of issue 11 (50 runs, 20 Algorithm 2 runs, the envelope 0-20 deg
# through the services) and the report's own run (1121 s in the last CI). CI runs them after
# `make test`.
test-long: $(STAMP)
	$(PY) -m pytest -q --durations=5 -m long --ignore=tests/containers

# docker-compose.yml in real containers: podman offline (docs/containers.md, "How CI runs it").
test-containers: $(STAMP)
	PY=$(PY) bash scripts/containers/prepare.sh
	$(PY) scripts/containers/stack.py
	HFA_CONTAINERS_PREPARED=1 $(PY) -m pytest -q tests/containers

test-unit: $(STAMP)
	$(PY) -m pytest -q tests/unit

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(PY) -m bench

# One simulated hour in lockstep (issue 12): memory, steps, state size. Not in `make test`.
soak: $(STAMP)
	$(PY) -m bench.soak

report: $(STAMP)
	$(PY) -m report

# The documentation site (MkDocs, Material theme) into site/; --strict: a broken link or a
# stale generated reference page fails the build (and so `make test`).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

clean:
	rm -rf $(VENV) .pytest_cache
