# fm2gym — the README's commands. Everything installs into .venv through constraints.txt.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
PIP     := $(BIN)/pip install --constraint constraints.txt
OUT     ?= runs/demo

.PHONY: setup demo test test-slow bench lint clean

$(BIN)/fm2gym: pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --constraint constraints.txt pip setuptools wheel
	# torch first, pinned, so that stable-baselines3 does not pull a CUDA build
	$(PIP) --quiet torch
	$(PIP) --quiet -e '.[rl,demos,dev,sweep,zoo]'
	touch $@

setup: $(BIN)/fm2gym

demo: setup
	$(BIN)/fm2gym demo --out $(OUT)

test: setup
	$(BIN)/python -m pytest -q

test-slow: setup
	$(BIN)/python -m pytest -q -m slow

bench: setup
	$(PIP) --quiet -e '.[bench]'
	$(BIN)/python scripts/bench_fm2.py
	$(BIN)/python scripts/bench_hand.py
	$(BIN)/python scripts/bench_planner.py
	$(BIN)/python scripts/bench_env.py
	$(BIN)/python scripts/bench_reset.py
	$(BIN)/python scripts/bench_expert.py --episodes 100 --jobs 2
	$(BIN)/python scripts/bench_expert.py --hand five_finger --episodes 100 --first-seeds 0 --jobs 2
	$(BIN)/python scripts/bench_soak.py
	$(BIN)/python scripts/bench_train.py --steps 2000
	$(BIN)/python scripts/bench_train.py --short-episodes

lint: setup
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build dist *.egg-info runs
