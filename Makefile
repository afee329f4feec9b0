# Two entry points (see README): `make demo` runs the CoGiRo comparison, `make test` the tests;
# `make docs` builds the documentation site. Each creates the virtual environment .venv when it
# is missing, with the versions pinned in constraints.txt (those the documented figures were
# measured with). `make demo SCENARIO_TEXT='{duration: 10.0}'` layers an override on the scenario.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
RESULTS ?= results/cogiro_pick_and_place
SCENARIO_TEXT ?=
SITE ?= site

.PHONY: demo test docs docs-env diagrams benchmarks fidelity clean

$(BIN)/cdpr-drake: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test,plan]'
	touch $@

demo: $(BIN)/cdpr-drake
	$(BIN)/cdpr-drake compare scenarios/cogiro_pick_and_place.yaml --out $(RESULTS) \
		$(if $(SCENARIO_TEXT),--scenario-text '$(SCENARIO_TEXT)')

test: $(BIN)/cdpr-drake
	$(BIN)/python -m pytest

# The `docs` extra (MkDocs, Material, mkdocstrings, the notebook tools): `make test` does not
# install it (its tests then skip, naming it); .ci/run does, through `make docs-env`.
$(BIN)/mkdocs: $(BIN)/cdpr-drake
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test,plan,docs]'
	touch $@

docs-env: $(BIN)/mkdocs

# The site of docs/ (mkdocs.yml) into $(SITE), refusing every warning (a broken link, a missing page).
docs: $(BIN)/mkdocs
	$(BIN)/mkdocs build --strict --site-dir $(SITE)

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
	rm -rf $(VENV) results $(SITE)
