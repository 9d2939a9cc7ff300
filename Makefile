# One command to set up and run the demo, one to set up and run the tests.
VENV ?= .venv
OUT ?= outputs/demo
STAMP := $(VENV)/.xekbc-installed
export HF_HUB_OFFLINE := 1
export HF_LEROBOT_HOME ?= $(CURDIR)/outputs/hf_lerobot_home

.PHONY: setup demo lint test bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/bootstrap.sh
	@bash scripts/bootstrap.sh $(VENV)
	@touch $@

demo: setup
	$(VENV)/bin/xekbc demo --out $(OUT)

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

test: lint
	$(VENV)/bin/python -m pytest $(PYTEST_ARGS)

# The speed measurements, each self-contained; the other scripts in benchmarks/ measure policies and
# references and take the inputs their docstrings name.
SPEED_BENCHMARKS = benchmarks/policy_speed.py benchmarks/retarget_speed.py benchmarks/triangulation_speed.py

bench: setup
	@for script in $(SPEED_BENCHMARKS); do echo "== $$script"; $(VENV)/bin/python $$script || exit 1; done

clean:
	rm -rf $(VENV) outputs .pytest_cache
