# mmrbd — the two set-up commands are `make demo` and `make test`; each builds .venv when missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test bench lint venv clean docs package mutation figures

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/mmrbd demo --out out

# pytest-xdist: one worker per core (`-n auto`); a single file runs serially as usual
test: $(STAMP)
	$(PY) -m pytest -q -n auto

bench: $(STAMP)
	$(PY) bench/bench_dynamics.py
	$(PY) bench/bench_controllers.py

# mutation testing (mutmut 3; minutes on 2 cores, not part of `make test`): the modules and the
# tests run per mutant are in pyproject.toml [tool.mutmut]; the score is printed at the end
mutation: $(STAMP)
	$(PY) -m pip install --quiet -e ".[mutation]"
	rm -rf mutants
	$(VENV)/bin/mutmut run --max-children 2 || true
	$(PY) bench/mutation_score.py

# each paper's plotted case, drawn with the paper's axes (~5 min): out/paper_figures/, see
# docs/paper_figures.md
figures: $(STAMP)
	$(PY) examples/paper_figures.py --out out/paper_figures

lint: $(STAMP)
	$(VENV)/bin/ruff check mmrbd controllers tests examples bench
	$(VENV)/bin/mypy

DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e ".[dev,docs]"
	touch $(DOCS_STAMP)

# the documentation site, built with warnings as errors (a broken reference fails); output in site/
docs: $(DOCS_STAMP)
	$(VENV)/bin/mkdocs build --strict --site-dir site

# wheel + sdist, twine check, and the wheel installed and run in a clean venv outside the checkout
package: $(STAMP)
	PY=$(PY) bash .ci/check_package

clean:
	rm -rf $(VENV) out site dist .pytest_cache .mypy_cache .ruff_cache mutants
