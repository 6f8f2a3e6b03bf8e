# ftdob_ros: `make demo` and `make test` set everything up on a fresh machine.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out
# each node process of the tests gets its own ROS_DOMAIN_ID; keep discovery on this host
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export MPLBACKEND ?= Agg

.PHONY: venv test demo reproduce bench bench-graph clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt setup.py setup.cfg pyproject.toml package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt -r requirements-dev.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	$(BIN)/python -c "import rclpy, rosbags, ftdob_ros.core"
	touch $(STAMP)

# pytest exits 5 when it collects nothing: that is a failure here, not a pass
test: venv
	@$(BIN)/python -m pytest -q -p no:cacheprovider $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests"; exit 1; fi; exit $$rc

demo: venv
	$(BIN)/ftdob demo --out $(OUT)/demo

reproduce: venv
	$(BIN)/ftdob reproduce --out $(OUT)/reproduce --json $(OUT)/reproduce/reproduce.json

bench: venv
	$(BIN)/ftdob bench --json $(OUT)/bench.json

bench-graph: venv
	$(BIN)/ftdob bench --graph --json $(OUT)/bench_graph.json

clean:
	rm -rf $(VENV) build install log $(OUT) *.egg-info
