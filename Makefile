# Two commands do everything on a fresh clone: `make book` and `make test`.
# Both create .venv when it is missing and install the pinned environment
# (requirements.lock) plus fttools in editable mode.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
PIP    := $(BIN)/python -m pip --disable-pip-version-check

CHROMIUM ?= /usr/bin/chromium

.PHONY: book test truth lint notebooks-clean browser browser-test clean distclean lock help mutation

help:
	@echo "make book   - execute every notebook, build the HTML book into book/_build/html and"
	@echo "              check every page in headless Chromium (screenshots in book/_build/screenshots)"
	@echo "make test   - ruff (notebook code at 88 columns), the output-free notebook check,"
	@echo "              unit/property/doc tests (the chapters' layout among them) and nbval"
	@echo "make truth  - recompute Chapter 8's brute-force results in notebooks/data (the paper's resolution; three cases, about half an hour on 2 cores)"
	@echo "make clean  - remove the book build and caches, the result cache build/fttools-cache among them"
	@echo "              (keeps .venv; 'make distclean' removes it too)"
	@echo "make lock   - regenerate requirements.lock from pyproject.toml in a scratch venv"
	@echo "make mutation - mutation testing of the core modules with mutmut ([tool.mutmut] in"
	@echo "              pyproject.toml; not part of 'make test'): the kill rate per module, and"
	@echo "              the survivors classified in tests/mutation_survivors.toml. About four"
	@echo "              hours on 2 cores; MUTANTS='fttools.theory.sink_scan*' runs one module"
	@echo "              again; an interrupted 'make mutation' goes on where it stopped"
	@echo ""
	@echo "The chapters' sweeps are cached in build/fttools-cache (shared by every chapter, by nbval"
	@echo "and by the book build; a result is reused only for the same parameters and fttools code)."
	@echo "FTTOOLS_CACHE=DIR uses another directory (absolute path), FTTOOLS_CACHE= none at all."

$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade "pip>=24"
	$(PIP) install --quiet -r requirements.lock
	$(PIP) install --quiet --no-deps --no-build-isolation -e .
	touch $@

book: $(STAMP) browser
	$(BIN)/jupyter-book build book --warningiserror --keep-going
	@test -f book/_build/html/index.html && echo "Book built: book/_build/html/index.html"
	$(MAKE) browser-test

# The built book in a real browser: Debian's Chromium driven by Playwright.
browser-test: $(STAMP) browser
	FTTOOLS_CHROMIUM=$(CHROMIUM) $(BIN)/python -m pytest -q tests/browser

# Debian's Chromium for the browser test, installed where missing (Playwright's own
# browser download needs the open internet and is never used).
browser:
	@test -x $(CHROMIUM) || { \
	  echo "Installing Debian's chromium for the browser test"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq chromium; }

# On every core (pytest-xdist); a file's tests stay in one worker (--dist loadfile), so that
# a notebook's cells run in order in one kernel and module fixtures are built once.
test: $(STAMP) lint notebooks-clean
	MPLBACKEND=Agg $(BIN)/python -m pytest -n auto --dist loadfile

# The heavy part of Chapter 8, committed in notebooks/data; the chapter checks samples live.
truth: $(STAMP)
	$(BIN)/python tools/compute_truth.py --workers $(or $(WORKERS),2)

# Mutation testing (issue 13): a pinned mutmut, installed into .venv where missing; results are
# cached in mutants/ (git-ignored), so a re-run only tests mutants of changed functions.
# MUTANTS='fttools.model.field.*' limits the run; WORKERS sets the parallel children (default 2).
MUTMUT_VERSION := 3.8.1

mutation: $(STAMP)
	@$(BIN)/python -c "import mutmut, sys; sys.exit(mutmut.__version__ != '$(MUTMUT_VERSION)')" \
	  2>/dev/null || $(PIP) install --quiet "mutmut==$(MUTMUT_VERSION)"
	MPLBACKEND=Agg $(BIN)/mutmut run --max-children $(or $(WORKERS),2) $(MUTANTS)
	$(BIN)/python tools/mutation_report.py

# Notebook code is formatted to the book's code box (88 columns; at 1280 px a longer line
# would scroll sideways): ruff format and E501 at that width, on code cells only.
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check src tests tools
	$(BIN)/ruff format --check --line-length 88 notebooks
	$(BIN)/ruff check --line-length 88 --select E501 notebooks

notebooks-clean: $(STAMP)
	$(BIN)/python tools/check_notebooks.py notebooks

clean:
	rm -rf book/_build build/fttools-cache .pytest_cache .ruff_cache .hypothesis
	find . -name __pycache__ -type d -not -path "./$(VENV)/*" -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)

lock:
	rm -rf /tmp/fttools-lock-venv
	$(PYTHON) -m venv /tmp/fttools-lock-venv
	/tmp/fttools-lock-venv/bin/python -m pip install --quiet --upgrade pip setuptools wheel
	/tmp/fttools-lock-venv/bin/python -m pip install --quiet ".[book,test,robots]"
	{ echo "# Pinned environment that builds the book and runs the tests (Python 3.11)."; \
	  echo "# Regenerate with 'make lock' after changing dependencies in pyproject.toml."; \
	  /tmp/fttools-lock-venv/bin/python -m pip freeze --all --exclude pip --exclude fttools; } > requirements.lock
	rm -rf /tmp/fttools-lock-venv
