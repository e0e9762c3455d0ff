# taichi-isph: every target makes its own virtual environment first.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
TIER   ?= ci
ARCH   ?= cpu
JOBS   ?= 2

.PHONY: venv test test-fast lint bench bench-peers reproduce report calibrate profiles clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $@

venv: $(VENV)/.installed

test: venv            ## unit tests + smoke tier + ci-tier validation (CPU)
	$(PY) -m pytest -q

test-fast: venv       ## unit tests only
	$(PY) -m pytest -q -m "not slow and not validation"

lint: venv
	$(VENV)/bin/ruff check taichi_isph validation reproduce reports tests bench tools

bench: venv           ## engine throughput table -> bench/results.json
	$(PY) bench/engine.py

calibrate: venv       ## re-measure the sigma calibration factors (Laplace slope)
	$(PY) tools/calibrate_sigma.py

profiles: venv        ## pairwise-profile comparison table (issue: profiles)
	$(PY) tools/compare_profiles.py

reproduce: venv       ## rerun every validation case at TIER, then build the report
	$(PY) -m reproduce --tier $(TIER) --arch $(ARCH) --jobs $(JOBS)

report: venv
	$(PY) -m reports

clean:
	rm -rf $(VENV) results reports/_build .pytest_cache
