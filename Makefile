# The two commands a user needs: `make reproduce` and `make test`.
# Each creates the local virtual environment .venv from scratch if it is missing
# and installs from PyPI only what it needs:
#   make reproduce  footplace itself (numpy, matplotlib)
#   make test       footplace with the dev, benchmark, mujoco, humanoid and docs extras
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= results
BASE_STAMP := $(VENV)/.installed-base
TEST_STAMP := $(VENV)/.installed-test
SITE ?= build/site

.PHONY: test test-slow reproduce docs bench lint clean venv mutation

venv: $(TEST_STAMP)

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# What `make reproduce` needs: the package and its two dependencies.
$(BASE_STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e .
	touch $@

# Everything the tests and `make docs` use (a superset of the above).
$(TEST_STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e '.[dev,benchmark,mujoco,humanoid,docs]'
	touch $@ $(BASE_STAMP)

test: $(TEST_STAMP)
	$(PY) -m pytest -q

test-slow: $(TEST_STAMP)
	$(PY) -m pytest -q -m slow

reproduce: $(BASE_STAMP)
	$(VENV)/bin/footplace reproduce --out $(OUT)

# API reference from the docstrings plus the docs/ pages; any warning fails the build.
docs: $(TEST_STAMP)
	$(PY) -m mkdocs build --strict --quiet --site-dir $(SITE)

bench: $(TEST_STAMP)
	@echo "bench: timing every benchmark in benchmarks/ (one core each; numbers only, nothing fails on timing) ..."
	$(PY) benchmarks/run_all.py

# Mutation testing of experiments/metrics.py, estimation/ and control/online.py against the tests
# that cover them (pyproject.toml [tool.mutmut]); mutmut works on a copy in ./mutants, one process
# at a time. Slow (tens of minutes); `$(VENV)/bin/mutmut show NAME` prints one survivor's diff.
$(VENV)/.installed-mutation: $(TEST_STAMP)
	$(PY) -m pip install --quiet -e '.[dev,benchmark,mujoco,humanoid,docs,mutation]'
	touch $@

mutation: $(VENV)/.installed-mutation
	nice -n 10 $(VENV)/bin/mutmut run --max-children 1
	$(VENV)/bin/mutmut results

lint: $(TEST_STAMP)
	$(VENV)/bin/ruff check src tests benchmarks examples

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info src/*.egg-info
