#!/usr/bin/env python3
"""Runs a command with some programs hidden from its PATH (as on a machine without them).

    python tools/hide_programs.py dot chromium -- python -m pytest -q -rs

The command's PATH is one temporary folder of symbolic links to every other program of the
current PATH (the first of each name, as the shell finds it), so everything else still runs.
Exits with the command's exit code.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path


def path_without(hidden, path: str | None = None) -> tuple[tempfile.TemporaryDirectory, str]:
    """(the folder, to keep alive while it is used; its path): links to every executable on
    ``path`` (default: $PATH) except those named in ``hidden``."""
    folder = tempfile.TemporaryDirectory(prefix="hidden_programs_")
    seen = set(hidden)
    for directory in (path if path is not None else os.environ.get("PATH", "")).split(os.pathsep):
        try:
            entries = sorted(os.scandir(directory), key=lambda e: e.name)
        except OSError:
            continue
        for entry in entries:
            if entry.name in seen or not os.access(entry.path, os.X_OK) or entry.is_dir():
                continue
            seen.add(entry.name)
            os.symlink(os.path.abspath(entry.path), Path(folder.name) / entry.name)
    return folder, folder.name


def main(argv: list[str]) -> int:
    if "--" not in argv or argv.index("--") == len(argv) - 1:
        print("usage: hide_programs.py NAME... -- COMMAND [ARGS...]", file=sys.stderr)
        return 2
    split = argv.index("--")
    folder, bin_dir = path_without(argv[:split])
    with folder:
        return subprocess.run(argv[split + 1:], env={**os.environ, "PATH": bin_dir}).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
