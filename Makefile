# make run   - set everything up, run the default headless scenario into out/
# make test  - set everything up, run the test suite
# make bench - set everything up, print the benchmark tables
# make golden - rewrite tests/data/golden/ after a deliberate change of physics or rendering
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: setup gl run test bench golden clean scenarios

$(STAMP): pyproject.toml
	@test -n "$(PYTHON)" || { echo "make: no python3.11 or python3 on PATH" >&2; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[twin,test]"
	@touch $(STAMP)

setup: $(STAMP)

gl: setup
	@scripts/ensure-gl.sh $(BIN)/python

run: gl
	$(BIN)/twin run circle --out out --video

test: gl
	$(BIN)/python -m pytest

golden: gl
	$(BIN)/python -m pytest tests/test_golden_telemetry.py -q --regenerate-golden

bench: gl
	$(BIN)/python -m controller.bench
	$(BIN)/python -m twin.bench
	$(BIN)/python -m twin.sweep_bench
	$(BIN)/python -m calibration.bench

clean:
	rm -rf $(VENV) out build *.egg-info .pytest_cache .hypothesis

# the 2019 runs' scenarios in twin/scenario_data, rebuilt from data/ (twin make-scenario)
scenarios: gl
	$(BIN)/twin make-scenario data/real_runs/leftTurnKalman --name left-turn-2019 \
	  --description "the 2019 leftTurnKalman run: the truck's U-turn out of view, rebuilt from the car's log"
	$(BIN)/twin make-scenario data/real_runs/sporadicObscurationNoKalman --name sporadic-obscuration-2019 \
	  --description "the 2019 sporadicObscurationNoKalman run: the truck's path and the sheet's times from the log"
	$(BIN)/twin make-scenario data/overhead/30sCircle.toml --name circle-2019 \
	  --description "the 2019 30 s circle: 1.185 m radius, 0.409 m/s, counter-clockwise (overhead video)"
