# `make test` and `make report` each set up .venv (python3 -m venv) with the package and its plugins.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup warm test test-all report tune bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	test -n "$(NO_WARM)" || $(MAKE) --no-print-directory warm
	touch $(STAMP)

# Compile (and cache) numba's kernels once (`make setup NO_WARM=1` skips it), with the README's first commands and then every
# built-in planner, smoother and metric on tiny problems (planbench.warmup), so that they answer at once later.
# `plan` exits 1 when a capped ACO run finds no path: that still compiled everything it needed.
WARM_PLAN := $(BIN)/planbench plan maps/map2.txt --start 0,0 --goal 39,39
warm:
	@echo "compiling planbench's kernels (first run only, about a minute)"
	@$(BIN)/planbench check-map maps/map2.txt --start 0,0 --goal 39,39 > /dev/null
	@for p in astar thetastar; do $(WARM_PLAN) --planner $$p --json > /dev/null || exit 1; done
	@$(WARM_PLAN) --planner nms-eaco --param iterations=2 --json > /dev/null || test $$? -eq 1
	@$(BIN)/planbench plan maps/movingai/map3.scen --planner acs --param iterations=2 --json > /dev/null || test $$? -eq 1
	@$(BIN)/python -m planbench.warmup  # every built-in planner, smoother and metric (hybrid A*, rs-shortcut, B-spline, ...)

setup: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q -rs

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -rs -m ''

report: $(STAMP)
	$(BIN)/planbench reproduce paper
	$(BIN)/planbench reproduce head-to-head
	$(BIN)/planbench reproduce suite

# Every ACO variant tuned with the same budget on the training maps (reports/tune.toml); writes reports/tuned.toml,
# which reports/paper.toml's `tuned` experiment applies. Resumable (studies in reports/tune.sqlite); not part of `make report`.
tune: $(STAMP)
	$(BIN)/planbench tune reports/tune.toml -o reports/tuned.toml --trials 30 --seed 0 --store reports/tune.sqlite

bench: $(STAMP)
	for f in benchmarks/*.py; do $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
