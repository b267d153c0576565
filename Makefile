# Delineate — the two commands of the README, and a few helpers.
#   make demo   set up .venv, make a sample scene, run the main job on it, write out/
#   make test   install the system packages the tests use (scripts/system-packages.sh), set up .venv
#               with the test tools, run ruff, mypy and the whole pytest suite
#   make bench  run every benchmark (one at a time) into bench/results/NAME.json, then
#               make benchmarks-doc; `make bench-ld` (any NAME of BENCHES) runs one, ARGS="..."
#               passes it options
#   make qgis-plugin  build/delineate_qgis-VERSION.zip, the QGIS plugin for "Install from ZIP"
#   make qgis-styles  rewrite the plugin's QML styles with QGIS's own Python (qgis_plugin/make_styles.py)
#   make benchmarks-doc  write docs/benchmarks.md and the README's accuracy table from
#               bench/results/*.json (bench/report.py)

PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
OUT    ?= out

.PHONY: demo test system lint typecheck pytest openapi bench benchmarks-doc clean venv qgis-plugin qgis-styles

# bench/results/NAME.json comes from bench/NAME.py; accuracy_heldout is bench/accuracy.py on the
# ten rural scenes the rules were never tuned on; accuracy_fine is the defaults on scenes drawn at
# 1 m (auto takes the learned detector there). Each is written to a temporary file and moved
# into place only when its run succeeded (scripts/bench.sh).
BENCHES := realdata detector accuracy accuracy_heldout accuracy_fine ld raster hra stereo service editing evaluation
ARGS ?=

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Delineate needs Python 3.11 or newer, found " + sys.version.split()[0]'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	@rm -f $(VENV)/.installed-*
	@touch $@

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m delineate.app.demo --out $(OUT)/demo

system:
	@bash scripts/system-packages.sh

test: system $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .

typecheck: $(STAMP)
	$(BIN)/mypy

pytest: system $(STAMP)
	$(BIN)/python -m pytest -q

openapi: $(STAMP)
	$(BIN)/python -m delineate.app.openapi

bench: $(STAMP)
	@failed=""; for b in $(BENCHES); do $(MAKE) --no-print-directory bench-$$b ARGS= || failed="$$failed $$b"; done; \
	$(MAKE) --no-print-directory benchmarks-doc; \
	if [ -n "$$failed" ]; then echo "benchmarks that failed (their old results kept):$$failed"; exit 1; fi

bench-accuracy_heldout: $(STAMP)
	@PYTHON=$(BIN)/python bash scripts/bench.sh accuracy_heldout accuracy --first-seed 11 --kinds rural --no-real $(ARGS)

bench-accuracy_fine: $(STAMP)
	@PYTHON=$(BIN)/python bash scripts/bench.sh accuracy_fine accuracy --scene-resolution 1 --defaults --first-seed 11 --seeds 5 --kinds rural grid mountain --no-real $(ARGS)

bench-%: $(STAMP)
	@PYTHON=$(BIN)/python bash scripts/bench.sh $* $* $(ARGS)

qgis-plugin:
	$(PYTHON) qgis_plugin/package.py build

qgis-styles:
	QT_QPA_PLATFORM=offscreen /usr/bin/python3 qgis_plugin/make_styles.py

benchmarks-doc: $(STAMP)
	$(BIN)/python bench/report.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
