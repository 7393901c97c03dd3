# make run         - set everything up from the lock, run the default headless scenario into out/
# make test        - set everything up from the lock, lint, run the test suite
# make bench       - set everything up, print the benchmark tables (and write them to out/bench/)
# make docs        - build the documentation site (strict) into out/site
# make golden      - rewrite tests/data/golden/ after a deliberate change of physics or rendering
# make lock        - refresh uv.lock (and deploy/requirements-car.txt) to the newest versions pyproject allows
# make test-latest - the suite in .venv-latest, against the newest versions pyproject allows (not the lock)
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
EXTRAS := --extra twin --extra test --extra env --extra docs
UV_VERSION := 0.13.15
TOOLS := .tools
UV := $(TOOLS)/bin/uv
# uv installs the lock into .venv with this machine's Python; it never downloads an interpreter. It compiles the
# bytecode at install, so imports are as fast under PYTHONDONTWRITEBYTECODE or a read-only venv (scipy.stats 2.3 -> 1.1 s).
export UV_PYTHON_DOWNLOADS := never
export UV_PROJECT_ENVIRONMENT := $(VENV)

.PHONY: setup gl browser run test lint docs bench golden clean scenarios lock test-latest

$(UV):
	@test -n "$(PYTHON)" || { echo "make: no python3.11 or python3 on PATH" >&2; exit 1; }
	$(PYTHON) -m venv $(TOOLS)
	$(TOOLS)/bin/pip install --quiet "uv==$(UV_VERSION)"

$(STAMP): pyproject.toml uv.lock | $(UV)
	@$(UV) lock --check --python "$(PYTHON)" >/dev/null 2>&1 || { echo "make: uv.lock does not match pyproject.toml: run 'make lock' and commit uv.lock" >&2; exit 1; }
	$(UV) sync --locked --quiet --compile-bytecode --python "$(PYTHON)" $(EXTRAS)
	@touch $(STAMP)

setup: $(STAMP)

gl: setup
	@scripts/ensure-gl.sh $(BIN)/python

browser: setup
	@scripts/ensure-chromium.sh

run: gl
	$(BIN)/twin run circle --out out --video

lint: setup
	$(BIN)/ruff check .

test: gl browser lint
	$(BIN)/python -m pytest

lock: $(UV)
	$(UV) lock --upgrade --python "$(PYTHON)"
	$(UV) export --frozen --no-emit-project --extra car --no-header --no-annotate --no-hashes \
	  | grep -E '^filterpy==' > deploy/requirements-car.txt

# The newest versions the ranges allow, in a venv of their own: what a user who pip-installs gets next month.
test-latest: $(UV)
	$(UV) venv --quiet --allow-existing --python "$(PYTHON)" .venv-latest
	$(UV) pip install --quiet --python .venv-latest/bin/python --upgrade --resolution highest -e ".[twin,test,env,docs]"
	@scripts/ensure-gl.sh .venv-latest/bin/python
	@scripts/ensure-chromium.sh
	FOLLOWER_LATEST=1 .venv-latest/bin/python -m pytest

docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

golden: gl
	$(BIN)/python -m pytest tests/test_golden_telemetry.py -q --regenerate-golden

bench: gl
	$(BIN)/python -m benchmarks.controller
	$(BIN)/python -m benchmarks.twin
	$(BIN)/python -m benchmarks.sweep
	$(BIN)/python -m benchmarks.calibration
	$(BIN)/python -m benchmarks.fidelity
	$(BIN)/python -m benchmarks.env
	$(BIN)/python -m benchmarks.marker_reach
	$(BIN)/python -m benchmarks.pi_budget

clean:
	rm -rf $(VENV) .venv-latest $(TOOLS) out build *.egg-info .pytest_cache .hypothesis

# the 2019 runs' scenarios in twin/scenario/scenario_data, rebuilt from data/ (twin make-scenario)
scenarios: gl
	$(BIN)/twin make-scenario data/real_runs/leftTurnKalman --name left-turn-2019 --out twin/scenario/scenario_data \
	  --description "the 2019 leftTurnKalman run: the truck's U-turn out of view, rebuilt from the car's log"
	$(BIN)/twin make-scenario data/real_runs/sporadicObscurationNoKalman --name sporadic-obscuration-2019 --out twin/scenario/scenario_data \
	  --description "the 2019 sporadicObscurationNoKalman run: the truck's path and the sheet's times from the log"
	$(BIN)/twin make-scenario data/overhead/30sCircle.toml --name circle-2019 --out twin/scenario/scenario_data \
	  --description "the 2019 30 s circle: 1.185 m radius, 0.409 m/s, counter-clockwise (overhead video)"
