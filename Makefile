# vinenav — `make demo` and `make test` are all a new user needs.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo live-demo test bench lint typecheck clean

# The environment is (re)built from the exact pins whenever the lock or the project file changes.
$(STAMP): requirements.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/vinenav experiment --out demo_out --overwrite

# The live system on ROS 1: roscore, `vinenav simulate --live`, `vinenav node`, `rosbag record`,
# then the reports of what was recorded (scripts/live_demo.sh; LIVE_PRESET, LIVE_RATE).
live-demo: $(STAMP)
	@bash scripts/install_ros1.sh
	PYTHON=$(BIN)/python bash scripts/live_demo.sh --overwrite live_demo_out

# The report's browser test needs Debian's chromium, `vinenav node`'s tests Debian's ROS 1; the
# scripts install them once (apt-get).
test: $(STAMP)
	@bash scripts/install_chromium.sh
	@bash scripts/install_ros1.sh
	$(BIN)/python -m pytest -q --durations=20

bench: $(STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks
	$(BIN)/mypy

clean:
	rm -rf $(VENV) demo_out live_demo_out .pytest_cache .hypothesis
