"""Drake LeafSystems of the CDPR diagram, one concept a file."""
