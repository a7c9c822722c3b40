# `make demo` and `make test` set themselves up: a .venv is (re)built whenever it is
# missing or older than pyproject.toml.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-min lint format bench clean numba-cache

# numba's on-disk cache is keyed on each file's own source, not on the kernels it calls from
# other files: drop it whenever any source changed since it was last checked.
NUMBA_STAMP := .venv/.numba-stamp
# Then compile every kernel a default run uses once (holeseq warm-up, 110 s on 2 cores), so that no run
# spends its time limit compiling, and the package's bytecode (with PYTHONDONTWRITEBYTECODE
# set, as on some machines, every start would compile ~110 modules again: 0.1-0.3 s).
numba-cache: $(STAMP)
	@if [ -n "$$(find src -name '*.py' -newer $(NUMBA_STAMP) 2>/dev/null | head -n 1)" ] || [ ! -f $(NUMBA_STAMP) ]; then \
		find src -name '*.nbi' -delete; find src -name '*.nbc' -delete; \
		$(BIN)/python -m compileall -q src && \
		$(BIN)/holeseq warm-up && touch $(NUMBA_STAMP); fi

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP) numba-cache
	@mkdir -p out
	$(BIN)/holeseq inspect examples/panel.mpf --machine examples/machine.toml
	$(BIN)/holeseq optimize examples/panel.mpf --machine examples/machine.toml \
		-o out/panel.opt.mpf --report out/report.html --json out/summary.json
	@echo "report: out/report.html"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python tools/check_imports.py

test: lint numba-cache
	$(BIN)/python -m pytest

# The suite on the declared minimum versions of the runtime dependencies (pyproject.toml's
# `>=` and `~=` pinned with ==), in a venv of its own; the dev tools at their current versions.
MIN_VENV := .venv-min
test-min:
	@test -x $(MIN_VENV)/bin/python || $(PYTHON) -m venv $(MIN_VENV)
	$(MIN_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(PYTHON) tools/min_requirements.py > $(MIN_VENV)/constraints.txt
	$(MIN_VENV)/bin/python -m pip install --quiet -c $(MIN_VENV)/constraints.txt -e '.[dev]'
	NUMBA_CACHE_DIR=$(MIN_VENV)/numba-cache $(MIN_VENV)/bin/python -m pytest -p no:cacheprovider

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench: $(STAMP) numba-cache
	$(BIN)/python bench/move.py
	$(BIN)/python bench/matrix.py --sizes 500 1500 --candidates 20000
	$(BIN)/python bench/bound.py --budgets 3
	$(BIN)/python bench/timelimit.py
	$(BIN)/python bench/quality.py
	$(BIN)/python bench/clustered.py
	$(BIN)/python bench/configurations.py
	$(BIN)/python bench/linuxcnc_program.py

clean:
	rm -rf $(VENV) $(MIN_VENV) build src/*.egg-info .pytest_cache .ruff_cache
