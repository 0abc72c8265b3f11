# The two commands of the README: `make demo` (set up, run a mission) and `make test`.
.PHONY: setup demo test lint clean

setup: .venv/.installed

.venv/.installed: pyproject.toml scripts/setup.sh
	scripts/setup.sh

demo: setup
	.venv/bin/coexplore up

test: setup
	.venv/bin/python -m pytest -q
	.venv/bin/ruff check .
	.venv/bin/mypy common services bench

lint: setup
	.venv/bin/ruff check .
	.venv/bin/mypy common services bench

clean:
	rm -rf .venv build *.egg-info .pytest_cache .mypy_cache .ruff_cache
