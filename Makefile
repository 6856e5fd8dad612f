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

test: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest -q $(ARGS)
