"""Keeping numba's on-disk cache of the compiled kernels valid across files.

numba's ``cache=True`` reuses a kernel's machine code while the kernel's OWN source file is
unchanged, but a kernel compiled with another file's callees (`_kernels` inlined into `_polygon`)
or constants (the indices of `layouts`, frozen at compile time) would keep stale machine code
after an edit of that file. So `invalidate_stale`, before any kernel is compiled or loaded,
compares the content hash of every source in `_kernels.COMPILED_SOURCES` with the one recorded
beside the cache and, when it differs, deletes the cached machine code of all of them (compiled
again once) and records the new hash.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: The file beside the cached machine code that records the hash of the sources it was built from.
STAMP_NAME = "compiled_sources.sha256"


def sources_digest(package_dir: Path, modules) -> str:
    """sha256 over the names and contents of the modules ``modules`` of ``package_dir`` (paths
    relative to it without ``.py``, e.g. ``"tension/_polygon"``)."""
    digest = hashlib.sha256()
    for name in modules:
        path = Path(package_dir) / f"{name}.py"
        digest.update(name.encode() + b"\0")
        try:
            digest.update(path.read_bytes())
        except OSError:              # no source (a zipped install): nothing to track
            pass
    return digest.hexdigest()


def invalidate_stale(package_dir: Path, modules) -> bool:
    """Deletes numba's cached code (``__pycache__/MODULE.*.nbi`` and ``.nbc`` beside each module)
    of every module of ``modules`` when the sources' digest differs from the recorded one, then records it.
    Returns whether anything was invalidated. A cache folder that cannot be written is left
    alone (numba then compiles in memory or uses its own user-wide cache)."""
    cache = Path(package_dir) / "__pycache__"
    stamp = cache / STAMP_NAME
    current = sources_digest(package_dir, modules)
    try:
        if stamp.read_text() == current:
            return False
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for name in modules:
            source = Path(package_dir) / name
            for path in (source.parent / "__pycache__").glob(f"{source.name}.*.nb[ic]"):
                path.unlink(missing_ok=True)
        stamp.write_text(current)
    except OSError:
        return False
    return True


def cold(package_dir: Path, modules) -> bool:
    """Whether the compiled code of ``modules`` will be compiled rather than loaded: numba has
    cached none of it yet (no ``MODULE.*.nbi`` index beside any of them), as in a fresh clone or
    after `invalidate_stale` cleared it."""
    for name in modules:
        path = Path(package_dir) / name
        if any((path.parent / "__pycache__").glob(f"{path.name}.*.nbi")):
            return False
    return True
