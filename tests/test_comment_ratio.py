"""Prose against code (tools/comment_ratio.py): every module's docstring and comment lines at most
0.6 of its code lines (derivations live in docs/theory/, measurements in benchmarks/README.md),
and the counter counts a planted module's lines as its docstring says."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("comment_ratio", ROOT / "tools" / "comment_ratio.py")
comment_ratio = importlib.util.module_from_spec(spec)
sys.modules["comment_ratio"] = comment_ratio  # its dataclass looks its module up
spec.loader.exec_module(comment_ratio)

PLANTED = '''"""A module docstring
over two lines."""

# a comment line
x = 1  # a code line with a trailing comment


def f(a,
      b):
    """One docstring line."""
    text = """a string that is not a docstring
    spans code lines"""
    return a + b  # code
'''


def test_the_counter_counts_docstrings_comments_and_code():
    count = comment_ratio.count(PLANTED, "planted.py")
    # prose: 2 (module docstring) + 1 (comment) + 1 (function docstring); code: x, def (2 lines),
    # the string assigned (2 lines), return
    assert (count.prose, count.code) == (4, 6)
    assert count.ratio == 4 / 6 and count.judged


def test_a_package_description_and_the_schema_are_not_judged():
    assert not comment_ratio.count('"""Only a description."""\n', "pkg/__init__.py").judged
    assert not comment_ratio.count(PLANTED, "config/scenario.py").judged
    assert comment_ratio.over_limit([comment_ratio.count(PLANTED, "planted.py")])


def test_every_module_keeps_its_prose_within_the_limit():
    found = comment_ratio.counts(ROOT / "cdpr_drake")
    assert len(found) > 40
    assert [(c.path, round(c.ratio, 2)) for c in comment_ratio.over_limit(found)] == []
