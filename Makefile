# fleetd: `make demo` runs a simulated mission with the API; `make test` runs the whole suite.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-dev
LOG    := $(VENV)/install.log

.PHONY: demo test bench install clean

# The first run creates .venv and installs fleetd with its dependencies from wheels (about a
# minute or two); pip's own output goes to .venv/install.log and is shown only if the install fails.
$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "fleetd needs Python >= 3.11")'
	@test -x $(PY) || { echo "fleetd: creating the virtual environment $(VENV) (first run only)"; $(PYTHON) -m venv $(VENV); }
	@echo "fleetd: installing fleetd and its dependencies into $(VENV) (one to two minutes the first time; log: $(LOG))"
	@{ $(PY) -m pip install --upgrade pip && $(PY) -m pip install -e ".[dev]"; } > $(LOG) 2>&1 \
		|| { tail -n 40 $(LOG); echo "fleetd: the install failed; the whole log is $(LOG)"; exit 1; }
	@touch $(STAMP)
	@echo "fleetd: installed"

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/fleet-sim run --scenario default

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	@echo "fleetd: installing the benchmarks' references (the bench extra; log: $(LOG))"
	@$(PY) -m pip install -e ".[bench]" >> $(LOG) 2>&1 || { tail -n 40 $(LOG); exit 1; }
	$(PY) -m bench.run

clean:
	rm -rf $(VENV) runs .pytest_cache
