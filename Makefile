# Two commands: `make demo` and `make test`. Both create .venv when missing.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-all test-random test-browser lint bench clean chromium mutants

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11+ is needed, found " + sys.version.split()[0]'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@# numba compiles the loops once per installation (about 20 s; cached beside the
	@# sources): here, rather than in each of the suite's workers or in a first run
	@d=$$(mktemp -d) && $(BIN)/morphogen run quadruped --quiet --out $$d/q --physics floor \
	  --seconds 1 >/dev/null && for g in blob disc2d_regions; do \
	  $(BIN)/morphogen run $$g --quiet --out $$d/$$g >/dev/null || exit 1; done; rm -rf $$d
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/morphogen run genomes/blob.yaml --seed 0 --out out/blob --png out/blob/blob.png \
	  --rerun out/blob/blob.rrd
	$(BIN)/morphogen run genomes/quadruped.yaml --seed 0 --out out/quadruped \
	  --png out/quadruped/quadruped.png --color-by tissue --physics floor --seconds 10

# The browser test (tests/test_viewer_browser.py, marked `browser`) drives Debian's
# chromium, a minute of a software WebGL rasterizer: `make test-browser` runs it (after
# `make chromium`, as root, installs chromium; .ci/run does both). `make test` installs
# nothing outside the repository and leaves it out.
CHROMIUM ?= /usr/bin/chromium
chromium:
	@test -x $(CHROMIUM) || if [ "$$(id -u)" = 0 ]; then \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	else echo "make chromium: $(CHROMIUM) missing; run as root to install it"; exit 1; fi

# The suite runs on every core (pytest-xdist); each test is deterministic on its own.
# bytecode caches on (an environment may turn them off): both workers and the suite's
# command-line subprocesses import the package, and pytest rewrites every test module
test: $(STAMP)
	PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest -q -n auto --dist worksteal \
	  -m "not slow and not browser" -p no:randomly

test-browser: $(STAMP)
	$(BIN)/python -m pytest -q -m browser -p no:randomly tests/test_viewer_browser.py

# The suite in three shuffled orders (pytest-randomly): each test passes for its own reason,
# whatever ran before it in its process. About three times `make test`.
RANDOM_SEEDS ?= 1 2 3
test-random: $(STAMP)
	@for seed in $(RANDOM_SEEDS); do \
	  echo "make test-random: order $$seed"; \
	  $(BIN)/python -m pytest -q -n auto --dist load -m "not slow and not browser" \
	    --randomly-seed=$$seed || exit 1; \
	done

# Everything, the studies marked slow included (one more minute or two).
test-all: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist worksteal -p no:randomly

# Mutation testing (mutmut 3, tools/mutants.py): each module of [tool.morphogen.mutants] in
# pyproject.toml against its test files; mutants/ keeps the results, a second run goes on
# from them. MODULES="morphogen/expect.py ..." runs some; about an hour for all on 2 cores.
MODULES ?=
mutants: $(STAMP)
	$(BIN)/python -c 'import mutmut' 2>/dev/null || $(BIN)/python -m pip install --quiet -e '.[mutants]'
	$(BIN)/python tools/mutants.py $(MODULES)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy morphogen plugins --ignore-missing-imports

bench: $(STAMP)
	$(BIN)/python tools/bench_sa.py --out out/bench
	$(BIN)/python tools/bench_record.py --out out/bench

clean:
	rm -rf $(VENV) out build *.egg-info mutants
