# Compass: every target keeps DDS traffic on loopback.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
# Whole images over a 10 MB shared-memory segment, UDP on 127.0.0.1 only.
export FASTRTPS_DEFAULT_PROFILES_FILE ?= $(CURDIR)/config/fastdds_localhost.xml
export ROS_DOMAIN_ID ?= 42
export ROS_LOG_DIR ?= $(CURDIR)/build/ros_log
export HF_HUB_OFFLINE := 1
# One BLAS/OpenMP thread per process: the nodes share 2 cores, and spinning thread pools starve each other.
export OMP_NUM_THREADS ?= 1
export TRANSFORMERS_OFFLINE := 1
PY := .venv/bin/python
PYTEST_ARGS ?=

.PHONY: setup demo test lint colcon clean help

help:  ## list targets
	@grep -E '^[a-z]+:.*## ' Makefile | sed 's/:.*## /\t/'

setup:  ## create/update .venv (idempotent; seconds when nothing changed)
	@bash scripts/setup.sh

demo: setup  ## run the whole stack on a rendered recording: two intents, one abstention, a PNG
	@mkdir -p $(ROS_LOG_DIR)
	$(PY) -m compass_bringup.ros.demo --out out/demo

test: setup  ## run the test suite (unit, integration with real nodes, replay)
	@mkdir -p $(ROS_LOG_DIR)
	@[ -f data/tiny/manifest.json ] || $(PY) -m compass_perception.benchmark.cli generate --size tiny --seed 0 --out data/tiny
	OMP_NUM_THREADS=1 $(PY) -m pytest $(PYTEST_ARGS)

lint: setup  ## ruff with pydocstyle rules
	.venv/bin/ruff check src test benchmarks

colcon: setup  ## build all five packages with colcon into install/ (as on a full ROS 2 install)
	. .venv/bin/activate && AMENT_PREFIX_PATH=$(CURDIR)/.venv CMAKE_PREFIX_PATH=$(CURDIR)/.venv \
	  colcon build --base-paths src --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE=$(CURDIR)/.venv/bin/python

clean:  ## remove build outputs (keeps .venv)
	rm -rf build install log
