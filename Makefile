# One virtualenv under the repo holds every package (editable) and the dev tools.
# Every target but `clean` depends on `install`, so a fresh clone needs nothing but `make <target>`.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PACKAGES := $(patsubst %/pyproject.toml,%,$(wildcard packages/*/pyproject.toml))
# Optional extras installed for the tests and the examples (Ray Tune for experiments).
EXTRAS := packages/edriad_agent[minari,sweep] packages/reward_vision[minari]
STAMP := $(VENV)/.installed
# Rendering is headless unless a display is present.
ifeq ($(DISPLAY),)
export MUJOCO_GL ?= egl
endif
# Where torch comes from: empty takes pip's configured index; on a Linux machine whose index is
# PyPI, `make TORCH_INDEX=https://download.pytorch.org/whl/cpu` avoids the multi-GB CUDA build.
TORCH_INDEX ?=

.PHONY: install test test-slow bench lint format demo clean

install: $(STAMP)

$(STAMP): requirements-dev.txt $(addsuffix /pyproject.toml,$(PACKAGES))
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# torch first, pinned, so that no dependency pulls another build of it.
	$(PY) -m pip install --quiet torch==2.13.0 $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))
	$(PY) -m pip install --quiet -r requirements-dev.txt $(addprefix -e ,$(PACKAGES))
	$(PY) -m pip install --quiet $(addprefix -e ,$(EXTRAS))
	touch $@

# OpenMP threads spin briefly, then sleep: on an idle 2-core machine a float32 LayerNorm-critic
# update took 14.8 ms against 21.1 ms with OMP_WAIT_POLICY=PASSIVE, and spinning without a bound
# slowed updates ~10x when another process held a core (docs/RESULTS.md, "The main job").
demo: install
	GOMP_SPINCOUNT=10000 $(PY) examples/peg_demo.py $(DEMO_ARGS)

test: install
	$(PY) -m pytest

test-slow: install
	$(PY) -m pytest -m slow

bench: install
	$(PY) benchmarks/run_all.py

lint: install
	$(PY) -m ruff check packages tests benchmarks examples
	$(PY) -m ruff format --check packages tests benchmarks examples

format: install
	$(PY) -m ruff format packages tests benchmarks examples
	$(PY) -m ruff check --fix packages tests benchmarks examples

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
