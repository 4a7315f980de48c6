# Two commands on a fresh machine with Python >= 3.10:
#   make demo   -- set up, then fly the companion against simbridge over MAVLink: two processes in
#                  real time, the live view's address while it flies, the metrics and log at the end
#   make test   -- set up, then lint, type-check and run the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: demo test venv lint clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $@

venv: $(BIN)/.installed

demo: venv
	$(BIN)/redline-demo --out flight-demo

lint: venv
	$(BIN)/ruff check companion simbridge redline_mavlink tools tests
	$(BIN)/mypy

# the fast tier in this process; the real-time tier (real processes and sockets, mostly waiting
# on the wall clock) two tests at a time
test: lint
	$(BIN)/pytest -q -m "not realtime"
	$(BIN)/pytest -q -m realtime -n 2

clean:
	rm -rf $(VENV) flight-demo
