# The two set-up commands of README.md. Each creates .venv and installs the project on first use.
PY := .venv/bin/python
STAMP := .venv/.installed

.PHONY: run test

$(STAMP): pyproject.toml
	python3 -m venv .venv
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	MUJOCO_GL=egl .venv/bin/scenarios run remove-ctb $(ARGS)

# The station's pages are tested in Debian's headless chromium (Playwright's own browser download
# cannot be used here): installed with apt-get when missing.
# The suite in two parts: everything else on both cores (pytest-xdist), then the timing checks
# alone, so another test's load cannot shift their clocks (exit 5: ARGS selected none of them).
# Tests go to the workers one by one, whole missions first (tests/conftest.py): the longest are
# spread over both cores instead of queued on one.
test: $(STAMP)
	command -v chromium >/dev/null || { apt-get update -qq && apt-get install -y -qq chromium; }
	MUJOCO_GL=egl $(PY) -m pytest -q -n 2 --maxschedchunk 1 -m "not serial" $(ARGS)
	MUJOCO_GL=egl $(PY) -m pytest -q -m serial $(ARGS) || [ $$? -eq 5 ]
