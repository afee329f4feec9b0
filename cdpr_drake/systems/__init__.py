"""Drake systems of the CDPR diagram, one concept a file (a LeafSystem, or a small Diagram
around one Python leaf whose stacked ports C++ primitives route; the rows of every stacked
vector are those of `cdpr_drake.layouts`)."""
