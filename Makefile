# The two commands a newcomer needs: `make demo` and `make test`. Each creates .venv on first use.
# pytest runs with --dist loadgroup (pyproject.toml): the Ray tests share one worker and one local Ray instance.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
export SDL_VIDEODRIVER ?= dummy
export SDL_AUDIODRIVER ?= dummy
export MPLBACKEND ?= Agg
export PYGAME_HIDE_SUPPORT_PROMPT := 1

.PHONY: demo test lint bench reproduce docs recordings clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev,ray]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/hcs-gym demo

test: $(STAMP)
	$(BIN)/ruff check hcs_gym agents tests benchmarks experiments recordings
	$(BIN)/python -m pytest -n 2 -q

lint: $(STAMP)
	$(BIN)/ruff check hcs_gym agents tests benchmarks experiments recordings
	$(BIN)/ruff format --check hcs_gym agents tests benchmarks experiments recordings

# Every speed benchmark, then every reproduction of the article, each with its defaults (reproduce: hours).
bench: $(STAMP)
	for script in benchmarks/*.py; do $(BIN)/python $$script || exit 1; done

reproduce: $(STAMP)
	for script in experiments/*.py; do $(BIN)/python $$script || exit 1; done

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

recordings: $(STAMP)
	$(BIN)/python recordings/make_recordings.py

clean:
	rm -rf $(VENV) runs site .pytest_cache .ruff_cache
