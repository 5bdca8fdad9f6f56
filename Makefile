# One-command set-up: every target creates .venv and installs sadrl if needed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# make test's pytest-xdist workers (auto: one per CPU core); TEST_WORKERS=0 runs serially
TEST_WORKERS ?= auto
STAMP  := $(VENV)/.installed

.PHONY: demo test test-all lint bench clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# constraints.txt pins the CPU build of torch (an unpinned torch pulls CUDA)
	$(BIN)/python -m pip install --quiet -c constraints.txt torch==2.13.0
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/sadrl reproduce agw --preset demo --out runs/demo-agw
	@echo "open runs/demo-agw/report.md"

test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS)

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ""

bench: $(STAMP)
	$(BIN)/sadrl bench

lint: $(STAMP)
	$(BIN)/ruff check sadrl tests benchmarks
	$(BIN)/ruff format --check sadrl tests benchmarks

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
