# The two commands of the README:
#   make report   render the scene library with both renderers and write reports/latest/
#   make test     run the test suite
# Both set up .venv (and libllvm19, as root) on first use.
VENV   := .venv
STAMP  := $(VENV)/.installed
LC     := $(VENV)/bin/lightcheck

.PHONY: report render test bench clean

$(STAMP): pyproject.toml scripts/bootstrap.sh
	@bash scripts/bootstrap.sh

report: $(STAMP)
	$(LC) report --out reports/latest

render: $(STAMP)
	$(VENV)/bin/python scripts/render_library.py --out reports/latest/renders

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q

bench: $(STAMP)
	$(VENV)/bin/python benchmarks/bench_local.py

clean:
	rm -rf reports/latest .cache
