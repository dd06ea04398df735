# The front door's commands (see README.md). Each installs what it needs first, so on a
# fresh machine `make run` and `make test` are all the set-up there is.
PYTHON ?= python3
PIP_FLAGS ?= --quiet --disable-pip-version-check

.PHONY: install run smoke test test-fast lint bench ui

install:
	bash scripts/install-vulkan.sh
	bash scripts/install-browser.sh
	bash scripts/install-postgres.sh
	$(PYTHON) -m pip install $(PIP_FLAGS) -e '.[test,rl,ray,server]'
	# robomimic's loader reads the demonstrations in a test; its own requirements
	# (egl_probe, torchvision) are not needed for that and do not install here
	$(PYTHON) -m pip install $(PIP_FLAGS) --no-deps robomimic==0.3.0

run: install            ## the main job: ViTaR on the univtac suite, PyBullet
	harness run suite=univtac method=vitar

smoke: install          ## a few episodes per task, end to end
	harness run suite=univtac method=reference protocol=smoke

lint: install           ## style, and the layers' import contracts (pyproject.toml)
	$(PYTHON) -m ruff check .
	lint-imports --no-cache

# Two xdist workers, one per core (tests/conftest.py says which modules keep to one worker).
PYTEST = $(PYTHON) -m pytest -q -n 2 --dist loadgroup

test: lint              ## what CI runs: every test
	$(PYTEST)

test-fast: lint         ## the fast tier: everything but the every-simulator and CLI tests
	$(PYTEST) -m "not slow"

bench: install          ## speed figures (benchmarks/speed.py)
	$(PYTHON) -m benchmarks.speed

ui: install             ## MLflow UI on the local store
	harness ui
