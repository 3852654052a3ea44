# The verbs of rattle-sweep. The first use of any target creates .venv and installs.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
# Every dependency's version, extras included (uv pip compile; `make lock` refreshes it).
# Installs take it as constraints: what an extra needs comes at the locked version.
LOCK   := requirements.lock
UV     := uv==0.13.8

FIGURES := fig06-07 fig08 fig09 fig10 fig11 fig12 fig14-15 fig16 fig18-19

.PHONY: run test test-fast lint lock bench studies readme-figures docs damper-study clean $(FIGURES) \
	grid-example sample-example onset-example fuzz refcount bench-targets bench-peers

$(STAMP): pyproject.toml $(LOCK)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c $(LOCK) \
		-e '.[dev,dask,plots,sensitivity,audio,html]'
	touch $(STAMP)

# Re-resolve every dependency (all extras, any platform, Python 3.11) into $(LOCK);
# run it after changing pyproject.toml's dependencies or extras, then commit the lock.
lock:
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check '$(UV)'
	$(BIN)/uv pip compile pyproject.toml --all-extras --universal --python-version 3.11 \
		--quiet -o $(LOCK)

run: $(STAMP)
	$(BIN)/rattle-sweep temperature 20:80:5

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# Kernels, records, parsers and CLI errors, no sweep (tests/conftest.py FAST_MODULES): < 1 min.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m fast -q

# The browser test of report --html needs Debian's chromium (Playwright drives it; no
# browser download). Installed here as root where it is missing (CI runs as root).
CHROMIUM := /usr/bin/chromium
$(CHROMIUM):
	apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium

test: $(STAMP) lint $(CHROMIUM)
	$(BIN)/python -m pytest

# The CLI property test at length (tests/test_cli_property.py): random examples, failures
# kept in .hypothesis/ and replayed first next time. FUZZ_EXAMPLES=N to change the count.
FUZZ_EXAMPLES ?= 2000
# Reference-count call sites in the compiled kernels under generic, skylake-avx512 and znver5
# (tests/test_refcount.py; three cold compiles, several minutes).
refcount: $(STAMP)
	RATTLE_REFCOUNT=1 $(BIN)/python -m pytest tests/test_refcount.py -q

fuzz: $(STAMP)
	RATTLE_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(BIN)/python -m pytest tests/test_cli_property.py -q

# The compiled peers (CyRK, scikit-sundae) are a benchmark-only extra: tried, not required
# (run.py reports a missing peer as "not installed"; a failed install is tried again on the
# next bench). BENCH_ARGS=--scale adds the Dask run.
BENCH_STAMP := $(VENV)/.bench-stamp
$(BENCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c $(LOCK) -e '.[bench]' \
		&& touch $@ \
		|| echo "compiled peers not installed: the bench reports them as missing"

bench: $(BENCH_STAMP)
	$(BIN)/python benchmarks/run.py $(BENCH_ARGS)

# The kernels per CPU target only (benchmarks/targets.py: generic, haswell, the host, the
# AVX-512 targets where this CPU has them; own process and Numba cache each, with the naive
# pair kernel), rewriting that section of benchmarks/README.md: ~10 minutes.
bench-targets: $(STAMP)
	$(BIN)/python benchmarks/targets.py $(BENCH_ARGS)

# The race against the compiled peers only (benchmarks/scipy_compare.py: CyRK, CVODE, SciPy
# at equal accuracy), rewriting that section of benchmarks/README.md: ~2-3 minutes.
bench-peers: $(BENCH_STAMP)
	$(BIN)/python benchmarks/scipy_compare.py

# One target per paper figure, each running its study file from studies/.
$(FIGURES): $(STAMP)
	$(BIN)/rattle-sweep study studies/$@.toml

studies: $(FIGURES)

# One example of each design study (studies/design-*.toml, short windows).
grid-example: $(STAMP)
	$(BIN)/rattle-sweep study studies/design-grid.toml
	$(BIN)/rattle-sweep report results/design-grid --plots

sample-example: $(STAMP)
	$(BIN)/rattle-sweep study studies/design-sample.toml --plots

onset-example: $(STAMP)
	$(BIN)/rattle-sweep study studies/design-onset.toml --plots

# The figures shown in the README (docs/figures/), drawn from two sweeps.
readme-figures: $(STAMP)
	$(BIN)/python scripts/readme_figures.py

# The generated parts of docs/gearbox-format.md (example, key tables) from the schema.
docs: $(STAMP)
	$(BIN)/python scripts/gearbox_format_doc.py

# Clutch pre-damper study (MODEL.md §2 driveline): RR max against k1 and T_h,1 at 39.4 °C.
damper-study: $(STAMP)
	$(BIN)/python scripts/damper_study.py

clean:
	rm -rf $(VENV) build *.egg-info
