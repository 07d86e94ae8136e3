# The README's two commands. Each sets itself up on a fresh machine: it creates .venv if missing
# and installs the project with the pinned stack (constraints.txt) before acting.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: demo test lint typecheck pytest pytest-nojit browser bench clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24"
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

# The main job: assist-as-needed reaching (10 s) with its log, metrics, plots, HTML replay and
# the one-page report, all in one folder.
demo: $(STAMP)
	$(BIN)/exo-vsa demo assist-reaching --out $(OUT)/assist-reaching \
		--html $(OUT)/assist-reaching/replay.html --report $(OUT)/assist-reaching/report.html
	@echo "demo output: $(OUT)/assist-reaching/ (log.npz, metrics.json, *.png, replay.html, report.html)"

lint: $(STAMP)
	$(BIN)/ruff check exo_vsa tests bench demos
	$(BIN)/ruff format --check exo_vsa tests bench demos

typecheck: $(STAMP)
	$(BIN)/mypy exo_vsa

# The viz browser test needs Debian's chromium; install it if missing (CI runs as root on a
# clean machine). Tolerant of failure: without it the browser test skips and says why.
browser:
	@command -v chromium >/dev/null 2>&1 || ( (apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) >/dev/null 2>&1 \
		|| echo "warning: could not install chromium; the browser test will be skipped" )

pytest: $(STAMP) browser
	MPLBACKEND=Agg $(BIN)/pytest -q

# The kernels once more as plain Python (NUMBA_DISABLE_JIT=1): the physics does not depend on
# the compiler. The actuator, bank and allocator tests; simulations marked slow are left out.
NOJIT_TESTS := tests/test_bank.py tests/test_vsm.py tests/test_controller.py \
	tests/test_dynamics.py tests/test_coupled.py tests/test_dtm.py tests/test_allocator.py
pytest-nojit: $(STAMP)
	NUMBA_DISABLE_JIT=1 MPLBACKEND=Agg $(BIN)/pytest -q -m "not slow" $(NOJIT_TESTS)

test: lint typecheck pytest pytest-nojit

# The benchmarks; mujoco (optional, not a dependency) adds the MuJoCo peer to bench/tick.py.
bench: $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt mujoco || echo "mujoco not installed: no peer"
	$(BIN)/python bench/allocator.py
	$(BIN)/python bench/tick.py
	$(BIN)/python bench/features.py
	$(BIN)/python bench/viz.py
	$(BIN)/python bench/memory.py
	$(BIN)/python bench/demo.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
	rm -rf "$${XDG_CACHE_HOME:-$$HOME/.cache}/exo_vsa"  # the compiled kernels' cache
