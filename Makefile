# flapping_ros: the two commands of the README, and the rest.
# Everything here keeps DDS discovery on this machine (loopback and shared memory).
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
# Fast DDS: shared memory and UDP on 127.0.0.1 only (docs/live-rig.md, "Network"). To use the network:
#   make sim ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET FASTDDS_PROFILE=
FASTDDS_PROFILE ?= $(abspath config/fastdds_localhost.xml)
ifneq ($(FASTDDS_PROFILE),)
export FASTRTPS_DEFAULT_PROFILES_FILE := $(FASTDDS_PROFILE)
else
unexport FASTRTPS_DEFAULT_PROFILES_FILE
endif
export AMENT_PREFIX_PATH := $(abspath $(VENV))$(if $(AMENT_PREFIX_PATH),:$(AMENT_PREFIX_PATH),)
export PYTHONUNBUFFERED := 1
export MPLBACKEND := Agg

STAMP := $(VENV)/.installed

.PHONY: setup demo sim test test-fast lint bench paper clean shm-clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt constraints.txt setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check -c constraints.txt -r requirements-dev.txt
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps -e .
	touch $@

demo: $(STAMP)
	$(BIN)/python -m flapping_ros.ros.demo --out out/demo

# The live rig for a short demo (ROS 2 node flapping_sim; watch it with ros2 topic echo /odom).
SIM_SECONDS ?= 30
sim: $(STAMP)
	$(BIN)/flapping-ros sim --duration $(SIM_SECONDS) --ros-args --params-file config/sim.yaml -p real_time_factor:=2.0

test: $(STAMP)
	$(BIN)/python -m pytest -q test

# No rclpy context, no ROS process, no live rig, nothing slow (docs/testing.md, "Marks").
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q test -m "not ros and not live and not slow"

# ruff (pinned in requirements-dev.txt) with ruff.toml; test/test_lint.py runs the same check.
lint: $(STAMP)
	$(BIN)/ruff check .

# Every benchmark, one after the other (~8 min; run them on an otherwise idle machine).
bench: $(STAMP)
	$(BIN)/python benchmarks/bench_terminal_state.py
	$(BIN)/python benchmarks/bench_stepper.py
	$(BIN)/python benchmarks/bench_parameter_maps.py
	$(BIN)/python benchmarks/bench_sim.py
	$(BIN)/python benchmarks/bench_sim_markers.py
	$(BIN)/python benchmarks/bench_record.py
	$(BIN)/python benchmarks/bench_bag_read.py
	$(BIN)/python benchmarks/bench_bag_write.py
	$(BIN)/python benchmarks/bench_cdr_decode.py
	$(BIN)/python benchmarks/bench_message_definition.py
	$(BIN)/python benchmarks/bench_foxglove.py

# The paper's figures, tables and the bifurcation analysis (PNG, CSV, JSON in out/paper).
paper: $(STAMP)
	$(BIN)/flapping-ros paper --out out/paper

# Remove the Fast DDS shared-memory files in /dev/shm whose owner process is dead.
shm-clean: $(STAMP)
	$(BIN)/python -m flapping_ros.ros.shm_cleanup

clean:
	rm -rf $(VENV) build install log out
