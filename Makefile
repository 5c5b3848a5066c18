# uwscene: `make demo` and `make test` each do the whole set-up on a fresh Debian machine.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

.PHONY: setup lock demo test bench golden clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@$(PY) -c 'import sys; assert sys.version_info >= (3, 10), "uwscene needs Python >= 3.10"'
	@if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then \
	  if [ "$$(id -u)" = 0 ]; then (apt-get update -qq || true) && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libosmesa6 >/dev/null; \
	  else echo "libOSMesa is missing: run 'sudo apt-get install -y libosmesa6'"; fi; fi
	@if ! command -v osgconv >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ]; then (apt-get update -qq || true) && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq openscenegraph >/dev/null; \
	  else echo "osgconv (UWSim's .osg/.ive meshes) is missing: run 'sudo apt-get install -y openscenegraph'"; fi; fi
	@if ! $(PY) -m venv --help >/dev/null 2>&1 || ! $(PY) -c 'import ensurepip' >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ]; then (apt-get update -qq || true) && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null; \
	  else echo "python3 -m venv fails: run 'sudo apt-get install -y python3-venv'"; exit 1; fi; fi
	@[ -x $(VPY) ] || $(PY) -m venv $(VENV)
	$(VPY) -m pip install -q -c constraints.txt -e '.[dev]'
	@touch $(STAMP)

# refresh the pinned set-up on purpose: resolve pyproject's ranges in a fresh venv, freeze them
lock:
	rm -rf .venv-lock && $(PY) -m venv .venv-lock
	.venv-lock/bin/python -m pip install -q '.[dev]'
	{ sed -n '1,3p' constraints.txt; .venv-lock/bin/python -m pip freeze --all --exclude-editable | grep -iv '^uwscene\|^pip==\|^setuptools=='; } > constraints.txt.new
	mv constraints.txt.new constraints.txt && rm -rf .venv-lock build uwscene.egg-info
	@echo "constraints.txt refreshed: review 'git diff constraints.txt', then make setup && make test"

# the paper's black-box recovery: out/ gets log.csv, log.mcap, run.json, plots/ and frames/
demo: setup
	$(VENV)/bin/uwscene check scenes/blackbox_recovery.xml
	$(VENV)/bin/uwscene run scenes/blackbox_recovery.scenario.xml -o out --frames

test: setup
	$(VPY) -m pytest -n 2 --dist loadgroup tests

# every benchmarks/bench_*.py, its output teed to benchmarks/out/; then its figures, machine, load and
# versions into benchmarks/results.json, RESULTS.md's generated block and the README's Speed table
bench: setup
	$(VPY) benchmarks/report.py run

golden: setup
	$(VPY) -m pytest tests/test_render.py --regen-golden -q

clean:
	rm -rf $(VENV) out .pytest_cache
