# taichi-isph: every target makes its own virtual environment first.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
TIER   ?= ci
ARCH   ?= cpu
JOBS   ?= 2

.PHONY: venv test test-fast lint bench bench-quick bench-peers bench-peers-quick bench-pysph reproduce report calibrate profiles clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $@

venv: $(VENV)/.installed

# the bench extra (SPlisHSPlasH's pysplishsplash wheel, cp311 Linux) on top of the test extra
$(VENV)/.bench-installed: $(VENV)/.installed pyproject.toml
	$(PY) -m pip install -q -e '.[test,bench]'
	touch $@

# PySPH 1.0b2 builds from source (~3 min on 2 cores); best effort: bench/peers.py prints why where it is missing
$(VENV)/.pysph-installed: $(VENV)/.installed
	$(PY) -m pip install -q cython numpy setuptools mako cyarray compyle wheel \
	  && $(PY) -m pip install -q --no-build-isolation --no-binary pysph pysph==1.0b2 \
	  && touch $@ || echo "PySPH did not build: bench-peers runs without it"

bench-pysph: $(VENV)/.pysph-installed

# pytest-xdist: JOBS test processes, one test file each at a time (its module fixtures, e.g. the ci ensemble, run
# once), one Taichi thread each (tests/conftest.py). One process left a core idle: the small kernels are
# launch-bound and gained nothing from a second thread.
test: venv            ## unit tests + smoke tier + ci-tier validation (CPU)
	$(PY) -m pytest -q -n $(JOBS) --dist loadfile

test-fast: venv       ## unit tests only
	$(PY) -m pytest -q -n $(JOBS) --dist loadfile -m "not slow and not validation"

lint: venv
	$(VENV)/bin/ruff check taichi_isph validation reproduce reports tests bench tools

bench: venv           ## engine throughput tables -> bench/results.json (stored PPE coefficients), bench/results_stored_f32.json and bench/results_on_the_fly.json (3D)
	$(PY) bench/engine.py
	$(PY) bench/engine.py --ppe-coefficients stored_f32 --sizes 3d:1e4 3d:1e5 3d:1e6 --json bench/results_stored_f32.json
	$(PY) bench/engine.py --ppe-coefficients on_the_fly --sizes 3d:1e4 3d:1e5 3d:1e6 --json bench/results_on_the_fly.json

bench-quick: venv     ## the smallest sizes only (development)
	$(PY) bench/engine.py --quick --json /tmp/taichi-isph-bench-quick.json

bench-peers: $(VENV)/.bench-installed $(VENV)/.pysph-installed  ## ours vs SPlisHSPlasH / PySPH -> bench/peers.json
	$(PY) bench/peers.py

bench-peers-quick: $(VENV)/.bench-installed
	$(PY) bench/peers.py --quick --no-pysph --json /tmp/taichi-isph-peers-quick.json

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
