# sandfish: every target works from a clean clone on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: install demo test test-all bench lint reproduce reproduce-quick reproduce-dem reproduce-rft3d reproduce-dem-swim clean clean-cache \
	system-deps

install: $(STAMP)

# pip install -e compiles the native plugin (setup.py); `python -m sandfish.native build`
# recompiles it when a plugin source changed, or when pip's isolated build saw another mujoco
# than the venv's (a no-op when it is fresh).
$(VENV)/.pip-installed: pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[test]'
	touch $@

$(STAMP): $(VENV)/.pip-installed $(wildcard plugins/granular/*.c plugins/granular/*.h)
	$(BIN)/python -m sandfish.native build
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/sandfish demo --out docs/figures

# The fast suite (no root needed; tests that need LIGGGHTS skip where it is missing).
test: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

# Everything, the slow physics and packaging checks too (what CI runs, after system-deps).
test-all: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m sandfish.bench --out BENCHMARKS.md

reproduce: $(STAMP)
	$(BIN)/sandfish reproduce

reproduce-quick: $(STAMP)
	$(BIN)/sandfish reproduce --quick

# DEM rod drags (user mode, LP and CP), eq. 20 refits, eta: docs/dem/ (resumable in out/dem)
reproduce-rft3d: $(STAMP)
	$(BIN)/python -m sandfish.experiments.rft3d_report --out docs/rft3d/summary.json

# the body swimming in the DEM (user mode, hours per point, resumable in out/dem-swim):
# docs/dem/swim-runs, swim-summary.json, swim-report.json; then `make reproduce` renders it
reproduce-dem-swim: $(STAMP)
	$(BIN)/python -m sandfish.experiments.dem_swim_report --work out/dem-swim

reproduce-dem: $(STAMP)
	$(BIN)/python -m sandfish.dem.reproduce --work out/dem --out docs/dem

lint: $(STAMP)
	$(BIN)/ruff check sandfish tests examples

# System packages some tests need (the DEM cross-check runs Debian's LIGGGHTS); as root.
# Without them those tests skip and say why.
system-deps:
	@command -v liggghts >/dev/null 2>&1 || { \
	  echo "installing liggghts (Debian package) for the DEM cross-check"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts) >/dev/null || \
	  { echo "could not install liggghts: run 'apt-get install liggghts' as root"; exit 1; }; }

# numba caches each kernel per source file and does not see a change in a kernel it calls from
# another file (the DEM's step loop in sandfish/dem/integrate.py kept a cached bodies_forces of
# sandfish/dem/intruders.py after that file changed): after editing a numba kernel, run this.
clean-cache:
	find sandfish -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) build *.egg-info
