"""The compiled kernels' on-disk cache stays valid across files (`cdpr_drake._cache`).

numba reuses a kernel's cached machine code while the kernel's own file is unchanged, even when
a function it calls, compiled into it, lives in another file and has changed. Here, in a
throwaway package of two files (a callee and a caller that compiles it in): after an edit of
the callee only, the caller returns the old result without the guard and the new one with it.
And every module of the package that compiles kernels is among the sources the guard watches.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

from cdpr_drake import _kernels

PACKAGE = Path(_kernels.__file__).parent

INIT = """\
import importlib.util, os
from pathlib import Path
spec = importlib.util.spec_from_file_location("guard", {cache!r})
guard = importlib.util.module_from_spec(spec)
spec.loader.exec_module(guard)
if os.environ.get("GUARD") == "1":
    guard.invalidate_stale(Path(__file__).parent, ("callee", "caller"))
"""
CALLEE = "import numba\n\n\n@numba.njit(cache=True)\ndef offset(x):\n    return x + {value}\n"
CALLER = ("import numba\n\nfrom .callee import offset\n\n\n@numba.njit(cache=True)\n"
          "def shifted(x):\n    return 2.0 * offset(x)\n")


def run(root: Path, guard: bool) -> float:
    """shifted(1.0) in a fresh interpreter whose environment is this one's without any numba or
    Python setting another test (or the caller's shell) may have left (NUMBA_CACHE_DIR would move
    the cache away from the folder the guard cleans, NUMBA_DISABLE_JIT skip it), and which writes
    no bytecode: a stale .pyc of the edited callee would otherwise run its old code."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "PYTHON"))}
    env.update(GUARD="1" if guard else "0", PYTHONPATH=str(root), PYTHONDONTWRITEBYTECODE="1",
               PYTHONHASHSEED="0")
    out = subprocess.run([sys.executable, "-c", "from pkg.caller import shifted; print(shifted(1.0))"],
                         capture_output=True, text=True, env=env, cwd=root, check=True)
    return float(out.stdout.split()[-1])


def edit(path: Path, text: str) -> None:
    """Writes ``text`` (of another size) with a modification time 10 s after the old one: numba's
    cache (and Python's) keys a source on its size and mtime, which a fast edit could repeat."""
    before = path.stat()
    assert len(text.encode()) != before.st_size
    path.write_text(text)
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns + 10_000_000_000))


def test_editing_a_callee_invalidates_its_callers_cache(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(INIT.format(cache=str(PACKAGE / "_cache.py")))
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(CALLEE.format(value="1.0"))
    assert run(tmp_path, guard=True) == 4.0                       # compiled and cached
    assert list((pkg / "__pycache__").glob("caller.*.nbc"))
    edit(pkg / "callee.py", CALLEE.format(value="20.0"))          # the callee only
    assert run(tmp_path, guard=False) == 4.0                      # numba alone: stale
    assert run(tmp_path, guard=True) == 42.0                      # the guard: recompiled
    assert run(tmp_path, guard=True) == 42.0                      # and cached again


def test_every_module_with_kernels_is_a_watched_source():
    compiling = {path.relative_to(PACKAGE).with_suffix("").as_posix() for path in PACKAGE.rglob("*.py")
                 if re.search(r"\b_jit\b|\bnumba\.njit\b", path.read_text())}
    assert compiling <= set(_kernels.COMPILED_SOURCES), compiling - set(_kernels.COMPILED_SOURCES)
    assert "layouts" in _kernels.COMPILED_SOURCES    # its part indices are frozen into the kernels
    assert all((PACKAGE / f"{name}.py").is_file() for name in _kernels.COMPILED_SOURCES)
