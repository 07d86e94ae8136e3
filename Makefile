# The README's two commands. Each sets itself up on a fresh machine: it creates .venv if missing
# and installs the project with the pinned stack (constraints.txt) before acting.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: demo test lint typecheck pytest bench clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24"
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/exo-vsa datasheet --plot $(OUT)/datasheet
	@echo "demo output: $(OUT)/datasheet/"

lint: $(STAMP)
	$(BIN)/ruff check exo_vsa tests bench demos
	$(BIN)/ruff format --check exo_vsa tests bench demos

typecheck: $(STAMP)
	$(BIN)/mypy exo_vsa

pytest: $(STAMP)
	MPLBACKEND=Agg $(BIN)/pytest -q

test: lint typecheck pytest

bench: $(STAMP)
	$(BIN)/python bench/allocator.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
