# fleetd: `make demo` runs a simulated mission with the API; `make test` runs the whole suite.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-dev
LOG    := $(VENV)/install.log

.PHONY: demo test test-arm bench install clean web web-check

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

# The agent in an arm64 Debian root filesystem under qemu-user, against the simulator here (needs
# root, debootstrap and qemu-user-static; the root filesystem is kept in build/arm64-rootfs).
test-arm: $(STAMP)
	FLEETD_TEST_ARM=1 $(PY) -m pytest -s tests/arm

bench: $(STAMP)
	@echo "fleetd: installing the benchmarks' references (the bench extra; log: $(LOG))"
	@$(PY) -m pip install -e ".[bench]" >> $(LOG) 2>&1 || { tail -n 40 $(LOG); exit 1; }
	$(PY) -m bench.run

# The dashboard (web/, TypeScript): `make web` builds it into fleetd/dashboard/static, which is
# committed (a station installed from the wheel needs no Node.js); `make web-check` type-checks the
# sources and fails if the committed bundle is not their build.
web/node_modules/.installed: web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund
	@touch $@

web: web/node_modules/.installed
	cd web && npx tsc --noEmit -p . && node build.mjs

web-check: web/node_modules/.installed
	cd web && npx tsc --noEmit -p . && rm -rf ../build/web-check && node build.mjs ../build/web-check
	diff -r fleetd/dashboard/static build/web-check || { echo "fleetd/dashboard/static is not the build of web/src: run make web and commit it"; exit 1; }

clean:
	rm -rf $(VENV) runs .pytest_cache web/node_modules build/web-check
