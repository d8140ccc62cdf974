# The README's two commands are `make demo` and `make test`. Each builds what is missing
# (venv, pinned installs, colcon build) and is quick when nothing changed.
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
VENV_STAMP := $(VENV)/.installed-requirements
BUILD_STAMP := ros2_ws/install/.built
PKG_SOURCES := $(shell find ros2_ws/src -type f -not -path '*/__pycache__/*' -not -name '*.pyc')
ENV := source $(VENV)/bin/activate && source ros2_ws/install/setup.bash
COLCON_BUILD := colcon --log-base ros2_ws/log build --base-paths ros2_ws/src --build-base ros2_ws/build \
	--install-base ros2_ws/install --symlink-install --event-handlers console_direct- console_stderr+
CONDITION ?= C4
PHYSICS ?= model
WORLD ?=
PYTEST_ARGS ?=

.PHONY: help venv build test demo lock bench clean

help:
	@echo 'make demo   run the node graph on the shipped joystick session (CONDITION=C1..C5,'
	@echo '            PHYSICS=model|mujoco, WORLD=world file; docs/world.md)'
	@echo 'make test   set up everything that is missing, then run the whole test suite'
	@echo 'make bench  run every benchmark in bench/ and write bench/results/*.json'
	@echo 'make lock   re-resolve requirements.txt from requirements.in'

$(VENV_STAMP): requirements.txt
	@test -x $(VENV)/bin/python -a -f $(VENV)/bin/activate || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(VENV)/bin/python -m pip check
	@touch $@

venv: $(VENV_STAMP)

$(BUILD_STAMP): $(VENV_STAMP) colcon.meta $(PKG_SOURCES)
	@mkdir -p ros2_ws
	source $(VENV)/bin/activate && flock ros2_ws/.build.lock $(COLCON_BUILD)
	@touch $@

build: $(BUILD_STAMP)

test: $(BUILD_STAMP)
	$(ENV) && python -m pytest tests $(PYTEST_ARGS)

demo: $(BUILD_STAMP)
	@test -f scripts/demo.py || { echo 'make demo: scripts/demo.py (the node-graph demo of issue 7) does not exist yet; nothing to run' >&2; exit 1; }
	$(ENV) && python scripts/demo.py --condition $(CONDITION) --physics $(PHYSICS) \
		$(if $(WORLD),--world $(WORLD)) $(if $(EXECUTION),--execution $(EXECUTION))

# bench/machine.py is the scripts' shared module, not a benchmark.
BENCH_SCRIPTS := joy nav push sim check_speed graph world

bench: $(BUILD_STAMP)
	$(ENV) && for name in $(BENCH_SCRIPTS); do python "bench/$$name.py" || exit 1; done

lock:
	rm -rf .lock-venv && $(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install --quiet -r requirements.in
	.lock-venv/bin/python -m pip check
	.lock-venv/bin/python scripts/lock_requirements.py > requirements.txt
	rm -rf .lock-venv

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log log
