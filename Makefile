# dslam: every target sets itself up on a fresh machine (system library, virtual environment, package).
#   make demo                 two-robot KITTI-08 experiment on simulated scans (procedural route if ../shared is absent)
#   make demo DATA=path       ... on a KITTI poses file or a KITTI odometry folder you name
#   make test                 ruff, then the test suite (the import-layer test among them)
#   make bench                the simulator and odometry benchmarks of experiments/
#   make experiments          every paper table and figure dslam reproduces, then experiments/RESULTS.md

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.dslam-installed
OUT    ?= results
DATA   ?=
SUDO   := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: setup demo test bench experiments clean system-deps

setup: $(STAMP)

# open3d loads libusb-1.0 at import time; Debian/Ubuntu ship it as libusb-1.0-0.
system-deps:
	@if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then \
		echo "installing libusb-1.0-0 (needed by open3d)"; \
		if command -v apt-get >/dev/null; then \
			$(SUDO) apt-get update -qq && $(SUDO) apt-get install -y -qq libusb-1.0-0; \
		else echo "please install libusb-1.0 with your system's package manager" >&2; exit 1; fi; \
	fi

$(STAMP): pyproject.toml | system-deps
	@test -n "$(PYTHON)" || { echo "python3.11 not found" >&2; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test,bags,viewer,cluster]"
	@touch $(STAMP)

demo: setup
	$(BIN)/dslam demo --out $(OUT) $(if $(DATA),--data $(DATA))

test: setup
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

bench: setup
	$(BIN)/python experiments/bench_sim.py --out experiments/results/bench_sim.md

# every table and figure of the papers that dslam reproduces, then experiments/RESULTS.md (hours on 2 cores;
# finished runs are cached in results/experiments and reused)
experiments: setup
	$(BIN)/python experiments/results_page.py --run

clean:
	rm -rf $(VENV) results .pytest_cache
