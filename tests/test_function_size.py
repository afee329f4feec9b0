"""Function sizes (tools/function_size.py): no function outside the compiled kernels over 60
lines, none anywhere over 12 parameters, and the counter counts a planted module as its
docstring says."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("function_size", ROOT / "tools" / "function_size.py")
function_size = importlib.util.module_from_spec(spec)
sys.modules["function_size"] = function_size  # its dataclass looks its module up
spec.loader.exec_module(function_size)

PLANTED = '''
class A:
    def method(self, a, b=1, *rest, c, **options):
        """Five parameters: self is not one."""
        return a


@_jit
def kernel(x,
           y):
    def inner():
        return 0
    return x + y
'''


def test_the_counter_counts_lines_and_parameters():
    found = {f.name: f for f in function_size.functions(PLANTED, "planted.py")}
    assert set(found) == {"method", "kernel", "inner"}
    assert (found["method"].parameters, found["method"].lines, found["method"].compiled) == (5, 3, False)
    assert (found["kernel"].parameters, found["kernel"].lines, found["kernel"].compiled) == (2, 5, True)
    assert found["kernel"].where == "planted.py:9" and not found["inner"].compiled
    long_kernel = function_size.Function("k.py:1", "k", 200, 12, True)
    assert not long_kernel.over
    assert function_size.Function("f.py:1", "f", 61, 0, False).over
    assert function_size.Function("g.py:1", "g", 10, 13, True).over


def test_every_function_is_within_the_limits():
    found = function_size.package_functions(ROOT / "cdpr_drake")
    assert len(found) > 500
    assert [(f.where, f.name, f.lines, f.parameters) for f in found if f.over] == []
