# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo check test bench lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	@# MuJoCo renders offscreen through OSMesa (dualsim-render); install it where we may.
	@ldconfig -p | grep -q libOSMesa || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null \
	  && apt-get update -qq && apt-get install -y -qq libosmesa6 >/dev/null; } \
	  || echo "note: without libosmesa6, dualsim-render draws PyBullet only"
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/dualsim-tui --demo

# After every edit: ruff, and the kernel tier (no simulator, Zenoh, NAOqi or subprocess).
check: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest --kernel -q -n 2

# Everything, on both cores (a file's tests stay together in one process); the ten
# slowest are listed at the end.
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 --dist loadfile --durations=10

bench: $(STAMP)
	$(BIN)/dualsim-lab bench evaluators
	$(BIN)/dualsim-lab bench agreement
	$(BIN)/dualsim-lab bench settings
	$(BIN)/dualsim-lab bench pool
	$(BIN)/dualsim-lab bench scale
	$(BIN)/dualsim-lab bench robot
	$(BIN)/dualsim-lab bench console

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy models runtime evolver nao_bridge sims tui tools lab deploy

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .mypy_cache
