# Two commands: `make demo` runs the main job on the embedded default, `make test` runs the
# whole suite (ruff lint + format check, mypy over src/, then pytest). Both create or update
# .venv themselves.
# `make test-fast` leaves out the tests marked slow (each over about 10 s).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= out/demo

.PHONY: demo test test-fast lint typecheck venv clean bench dist

$(STAMP): pyproject.toml setup.py constraints.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[train,ray,clients,video,human,dev]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/gatherzoo demo --out $(DEMO_OUT)

lint: $(STAMP)
	$(BIN)/ruff check src tests train
	$(BIN)/ruff format --check src tests train

# mypy's settings are in pyproject.toml ([tool.mypy]): strict over src/gatherzoo.
typecheck: $(STAMP)
	$(BIN)/python -m mypy

test: lint typecheck
	$(BIN)/python -m pytest -q

test-fast: lint typecheck
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(STAMP)
	$(BIN)/gatherzoo bench fmm
	$(BIN)/gatherzoo bench env
	$(BIN)/gatherzoo bench plan
	$(BIN)/gatherzoo bench expert

# A wheel and an sdist in dist/ (they carry envs/ and maps/): pip install dist/gatherzoo-*.whl
dist: $(STAMP)
	rm -rf dist
	$(BIN)/python -m build --outdir dist

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache build dist
