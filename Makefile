# `make test` and `make report` each set up .venv (python3 -m venv) with the package and its plugins.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup test test-all report bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q -rs

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -rs -m ''

report: $(STAMP)
	$(BIN)/planbench reproduce paper
	$(BIN)/planbench reproduce head-to-head

bench: $(STAMP)
	for f in benchmarks/*.py; do $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
