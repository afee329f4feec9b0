"""Long experiments over many runs, each with its study file: the fidelity study (`fidelity`),
the fit to Table I (`paper_fit`), both read by `study_file` and run by `runner` (`cdpr-drake
study`), and the workspace study (`workspace_results`)."""
