"""Long experiments over many runs, each with its study file: the fidelity study (`fidelity`),
the fit to Table I (`paper_fit`) and the workspace study (`workspace_results`)."""
