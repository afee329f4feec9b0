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
    env = {**os.environ, "GUARD": "1" if guard else "0", "PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, "-c", "from pkg.caller import shifted; print(shifted(1.0))"],
                         capture_output=True, text=True, env=env, check=True)
    return float(out.stdout.split()[-1])


def test_editing_a_callee_invalidates_its_callers_cache(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(INIT.format(cache=str(PACKAGE / "_cache.py")))
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(CALLEE.format(value="1.0"))
    assert run(tmp_path, guard=True) == 4.0                       # compiled and cached
    assert list((pkg / "__pycache__").glob("caller.*.nbc"))
    (pkg / "callee.py").write_text(CALLEE.format(value="2.0"))    # the callee only
    assert run(tmp_path, guard=False) == 4.0                      # numba alone: stale
    assert run(tmp_path, guard=True) == 6.0                       # the guard: recompiled
    assert run(tmp_path, guard=True) == 6.0                       # and cached again


def test_every_module_with_kernels_is_a_watched_source():
    compiling = {path.relative_to(PACKAGE).with_suffix("").as_posix() for path in PACKAGE.rglob("*.py")
                 if re.search(r"\b_jit\b|\bnumba\.njit\b", path.read_text())}
    assert compiling <= set(_kernels.COMPILED_SOURCES), compiling - set(_kernels.COMPILED_SOURCES)
    assert "layouts" in _kernels.COMPILED_SOURCES    # its part indices are frozen into the kernels
    assert all((PACKAGE / f"{name}.py").is_file() for name in _kernels.COMPILED_SOURCES)
