# Two entry points (see README): `make demo` runs the CoGiRo comparison, `make test` the tests.
# Each creates the virtual environment .venv when it is missing, with the versions pinned in
# constraints.txt (those the README's figures were measured with).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
RESULTS ?= results/cogiro_pick_and_place

.PHONY: demo test diagrams benchmarks fidelity clean

$(BIN)/cdpr-drake: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'
	touch $@

demo: $(BIN)/cdpr-drake
	$(BIN)/cdpr-drake compare scenarios/cogiro_pick_and_place.yaml --out $(RESULTS)

test: $(BIN)/cdpr-drake
	$(BIN)/python -m pytest

diagrams: $(BIN)/cdpr-drake
	$(BIN)/python tools/update_diagrams.py

# The fidelity study (README "Which unmodelled effect moves which Table I cell"): the ablation,
# the fit to Table I, the held-out checks; runs what is missing in results/fidelity (resumed run
# by run) and rewrites docs/fidelity/ (ablation.csv/.md/.png; the 150 kg study runs the fit
# first: fit.md/.json, held_out.md, then mass_estimates.md). WORKERS=2 on an idle 2-core machine;
# SCHEDULER=tcp://host:8786 runs on a Dask cluster instead.
STUDY_WHERE = $(if $(SCHEDULER),--scheduler $(SCHEDULER),--workers $(or $(WORKERS),1))
fidelity: $(BIN)/cdpr-drake
	$(BIN)/cdpr-drake study scenarios/studies/cogiro_fidelity.yaml --out results/fidelity \
		--table docs/fidelity $(STUDY_WHERE)
	$(BIN)/cdpr-drake study scenarios/studies/cogiro_150kg.yaml --out results/fidelity/mass \
		--table docs/fidelity $(STUDY_WHERE)

clean:
	rm -rf $(VENV) results
