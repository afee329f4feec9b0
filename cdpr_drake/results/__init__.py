"""What a run leaves: its metrics (`metrics`), figures (`plots`), files and Table I (`report`)
and the diagram graphs (`graph_files`)."""
