"""Drake systems of the CDPR diagram, one concept a file (a LeafSystem, or a small Diagram
around one Python leaf whose stacked ports C++ primitives route)."""


def stacked_rows(layout) -> dict:
    """name -> its rows (a slice) in a vector that stacks the (name, size) parts of ``layout``
    in order (the one state group of a block's leaf)."""
    rows, start = {}, 0
    for name, size in layout:
        rows[name] = slice(start, start + size)
        start += size
    return rows
