"""Bad scenario files: the shipped scenarios (scenarios/*.yaml), mutated, seeded.

Each mutation is one of what a hand edit or a broken copy does to a file: a key deleted or
renamed (a typo), a value of the wrong type (number -> string, list -> number, number -> list
or mapping), garbage or an unbalanced bracket inserted, a number made negative, NaN, infinite,
zero or extreme, a line duplicated, a type tag changed, the file cut short (a half-written
copy), bytes that are not UTF-8. The bases: every shipped file, and the smallest one with a
``faults`` section setting every field. Every case must be loaded, or refused with a
`cdpr_drake.config.ScenarioError` whose message names the file; through the command line
(``cdpr-drake diagram``, which builds the diagram without simulating, and a few
``cdpr-drake simulate`` runs of 10 ms) no traceback reaches the user and the exit code is 0
(done) or 2 (scenario refused). The cases run in child processes (a crash of one cannot take
the test run down with it, and is reported with the case).

The fuzzing (this seed and others tried while writing it) found three bugs, now fixed, and
each kept as a regression test at the end: a huge duration crashed the feasibility check, a
huge payload box overflowed its inertia, and a huge waypoint coordinate made Drake abort the
process under the QP tension distribution.
"""

import random
import re
from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import cli
from cdpr_drake.config import ScenarioError, default_scenario_path, dump_scenario, load_scenario

SCENARIOS = sorted(default_scenario_path().parent.glob("*.yaml"))
#: Appended to the smallest shipped scenario as one more base, so the fault settings are fuzzed too.
FAULTS_SECTION = """
faults:
  encoder_counts_per_turn: 1048576
  encoder_noise_std: 0.0001
  encoder_speed_noise_std: 0.01
  noise_seed: 3
  sensor_delay_samples: 2
  torque_limit: 280.0
  allow_infeasible_trajectory: false
  payload_drop_time: 30.0
  payload_drop_duration: 0.001
  friction_drift_per_s: 0.001
  external_wrench: {start: 1.0, duration: 0.2, wrench: [500.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
"""
CASES_PER_FILE = 80
SEED = 20130611

KEY = re.compile(r"(?P<key>[A-Za-z_][A-Za-z0-9_]*)(?P<colon>\s*:)(?=\s|$)")
NUMBER = re.compile(r"(?<![\w.\-])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w.])")
LIST = re.compile(r"\[[^\[\]]*\]")
TAG = re.compile(r"![A-Za-z]+")
BAD_NUMBERS = ["-1.0", "-0.0", "0", "0.0", ".nan", ".NaN", ".inf", "-.inf", "1e308", "-1e308",
               "1e-300", "1.0e30", "-1.0e30", "123456789012345678901234567890", "1e400"]
WRONG_TYPES = ["abc", "'1.0'", "\"\"", "yes", "null", "~", "[]", "{}", "[1.0, 2.0]", "{a: 1}",
               "!JointPDConfig {}", "[[1.0]]", "2024-01-01", "0x10", "1_000"]
GARBAGE = ["[", "]", "{", "}", ":", ": :", ",", "- ", "!", "&a", "*a", "|", ">", "'", "\"", "\t",
           "%", "@", "`", "\x00", "{{", "]]", "? ", "#", "\\"]


def strip_comments(text: str) -> str:
    """The file without its comments (so that mutations hit keys and values, not prose)."""
    lines = []
    for line in text.splitlines():
        cut = re.search(r"(^|\s)#", line)
        lines.append(line[:cut.start()].rstrip() if cut else line)
    return "\n".join(line for line in lines if line.strip()) + "\n"


def replace_one(rng, pattern, text, make):
    """``text`` with one random match of ``pattern`` replaced by ``make(match)``; None if none."""
    matches = list(pattern.finditer(text))
    if not matches:
        return None
    m = rng.choice(matches)
    return text[:m.start()] + make(m) + text[m.end():]


def typo(rng, word: str) -> str:
    choice = rng.randrange(5)
    if choice == 0 and len(word) > 2:
        i = rng.randrange(len(word) - 1)
        return word[:i] + word[i + 1] + word[i] + word[i + 2:]
    if choice == 1:
        return word + "s"
    if choice == 2:
        return word.upper()
    if choice == 3:
        return word[:-1] if len(word) > 1 else "x"
    return rng.choice(["foo", "duration_s", "mass", "Scenario", "faults", "0", "true", "-"])


def mutate(rng, text: str) -> tuple[str, str | bytes]:
    """(what was done, the mutated text or bytes)."""
    lines = text.splitlines(keepends=True)
    kind = rng.choice(["delete_key", "rename_key", "wrong_type", "list_to_number",
                       "number_to_list", "garbage", "bad_number", "bad_number", "duplicate_line",
                       "tag", "truncate", "two", "bytes"])
    out = None
    if kind == "delete_key":
        keyed = [i for i, line in enumerate(lines) if KEY.search(line)]
        i = rng.choice(keyed)
        out = "".join(lines[:i] + lines[i + 1:])
        kind += f" line {i + 1}"
    elif kind == "rename_key":
        out = replace_one(rng, KEY, text, lambda m: typo(rng, m["key"]) + m["colon"])
    elif kind == "wrong_type":
        value = rng.choice(WRONG_TYPES)
        kind += f" {value!r}"
        out = replace_one(rng, rng.choice([NUMBER, LIST]), text, lambda m: value)
    elif kind == "list_to_number":
        out = replace_one(rng, LIST, text, lambda m: rng.choice(["3.0", "-1", ".nan", "0"]))
    elif kind == "number_to_list":
        out = replace_one(rng, NUMBER, text, lambda m: rng.choice(["[1.0, 2.0]", "[]", "{x: 1.0}"]))
    elif kind == "garbage":
        junk = rng.choice(GARBAGE)
        at = rng.randrange(len(text))
        kind += f" {junk!r} at {at}"
        out = text[:at] + junk + text[at:]
    elif kind == "bad_number":
        value = rng.choice(BAD_NUMBERS + ["-" + str(rng.uniform(0, 100))])
        kind += f" {value}"
        out = replace_one(rng, NUMBER, text, lambda m: value)
    elif kind == "duplicate_line":
        i = rng.randrange(len(lines))
        out = "".join(lines[:i + 1] + lines[i:])
    elif kind == "tag":
        out = replace_one(rng, TAG, text, lambda m: rng.choice(["!Nope", "", "!JointPDConfig", "!!str",
                                                                 "!DualSpaceAdaptiveConfig"]))
    elif kind == "truncate":
        at = rng.randrange(len(text))
        kind += f" at {at}"
        out = text[:at]
    elif kind == "two":
        first, text1 = mutate(rng, text)
        if isinstance(text1, bytes):
            return first, text1
        second, text2 = mutate(rng, text1)
        return f"{first} + {second}", text2
    elif kind == "bytes":
        at = rng.randrange(len(text))
        raw = text.encode()
        return f"bytes at {at}", raw[:at] + rng.choice([b"\xff\xfe", b"\xc3", b"\x80\x81"]) + raw[at:]
    if out is None:  # nothing of that kind in this file
        return mutate(rng, text)
    return kind, out


def bases():
    """(name, text without comments) of each shipped scenario, and one with every fault set."""
    out = [(path.stem, strip_comments(path.read_text())) for path in SCENARIOS]
    name, text = min(out, key=lambda base: len(base[1]))  # the smallest: mutations hit faults
    out.append((f"{name}+faults", text + FAULTS_SECTION))
    return out


def cases():
    rng = random.Random(SEED)
    out = []
    for name, base in bases():
        for k in range(CASES_PER_FILE):
            what, data = mutate(rng, base)
            out.append((f"{name}-{k:03d}", name, what, data))
    return out


CASES = cases()


def write_case(folder: Path, case_id: str, data) -> Path:
    path = folder / f"{case_id}.yaml"
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data)
    return path


def test_the_bases_load_and_the_shipped_ones_mean_the_same_without_comments(tmp_path):
    for path in SCENARIOS:
        stripped = tmp_path / path.name
        stripped.write_text(strip_comments(path.read_text()))
        assert dump_scenario(load_scenario(stripped)) == dump_scenario(load_scenario(path))
    name, text = bases()[-1]
    (tmp_path / "faults.yaml").write_text(text)
    assert load_scenario(tmp_path / "faults.yaml").faults.sensor_delay_samples == 2
    assert len(SCENARIOS) >= 2 and len(CASES) >= 200


# --- the cases run in child processes ------------------------------------------------------------
#
# A file can do worse than raise: Drake aborts the process on some non-finite input (see
# the regression tests at the end). The cases therefore run in a child process that reports one JSON line per case;
# when it dies, the case it was on is recorded as "aborted" and a new child goes on with the rest.

def child_main(mode: str, folder: str, ids_file: str) -> None:
    """The child: runs ``mode`` ("load", "diagram" or "simulate") on each case id of ``ids_file``."""
    import contextlib
    import io
    import json

    import numpy as np
    np.seterr(all="ignore")
    for case_id in Path(ids_file).read_text().split():
        path = Path(folder) / f"{case_id}.yaml"
        print(json.dumps({"start": case_id}), flush=True)
        result = {"id": case_id}
        if mode == "load":
            try:
                load_scenario(path)
                result["outcome"] = "loaded"
            except ScenarioError as e:
                result.update(outcome="refused", names_file=str(path) in str(e), message=str(e))
            except BaseException as e:  # noqa: BLE001 (what the test is for)
                result.update(outcome="error", error=f"{type(e).__name__}: {e}")
        else:
            out = io.StringIO()
            argv = (["diagram", str(path), "--out", str(Path(folder) / f"{case_id}.dot")]
                    if mode == "diagram" else
                    ["simulate", str(path), "--out", str(Path(folder) / f"{case_id}_out"),
                     "--scenario-text", "{duration: 0.01}"])
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
                try:
                    code = cli.main(argv)
                except BaseException as e:  # noqa: BLE001 (it must not escape main)
                    import traceback
                    traceback.print_exc()
                    code = f"raised {type(e).__name__}"
            result.update(code=code, output=out.getvalue(), file=path.name,
                          wrote=(Path(folder) / f"{case_id}.dot").is_file())
        print(json.dumps(result), flush=True)


def run_children(mode: str, folder: Path, ids: list[str]) -> dict:
    """{case id: result} of ``mode`` over ``ids``, restarting the child after a crash."""
    import json
    import subprocess
    import sys

    results, remaining = {}, list(ids)
    while remaining:
        ids_file = folder / f"ids_{mode}_{len(results)}.txt"
        ids_file.write_text("\n".join(remaining))
        child = subprocess.run([sys.executable, __file__, "child", mode, str(folder), str(ids_file)],
                               capture_output=True, text=True, timeout=600)
        started = None
        for line in child.stdout.splitlines():
            if not line.startswith("{"):
                continue
            record = json.loads(line)
            if "start" in record:
                started = record["start"]
            else:
                results[record["id"]] = record
        done = [i for i in remaining if i in results]
        if started is not None and started not in results:  # the child died on this case
            results[started] = {"id": started, "outcome": "aborted", "code": "aborted",
                                "returncode": child.returncode, "stderr": child.stderr[-2000:]}
        elif child.returncode != 0 or len(done) < len(remaining) and started is None:
            raise AssertionError(f"the {mode} child failed before any case: {child.stderr[-2000:]}")
        remaining = [i for i in remaining if i not in results]
    return results


def described(case_id) -> str:
    case = next(c for c in CASES if c[0] == case_id)
    return f"{case_id} ({case[1]}: {case[2]})"


@pytest.fixture(scope="module")
def case_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    for case_id, _, _, data in CASES:
        write_case(folder, case_id, data)
    return folder


def test_every_mutated_file_is_loaded_or_refused_naming_the_file(case_folder):
    results = run_children("load", case_folder, [c[0] for c in CASES])
    failures = []
    for case_id, r in results.items():
        if r["outcome"] == "refused" and r["names_file"] or r["outcome"] == "loaded":
            continue
        failures.append(f"{described(case_id)}: {r}")
    assert not failures, "\n".join(failures)
    outcomes = {k: sum(r["outcome"] == k for r in results.values()) for k in ("loaded", "refused")}
    # the mutations are neither all harmless nor all fatal
    assert outcomes["refused"] > len(CASES) // 3 and outcomes["loaded"] > len(CASES) // 20, outcomes


CLI_DIAGRAM = [c[0] for c in CASES[::4]]
CLI_SIMULATE = [c[0] for c in CASES[1::47]]


@pytest.mark.parametrize("mode, ids", [("diagram", CLI_DIAGRAM), ("simulate", CLI_SIMULATE)])
def test_the_command_line_never_shows_a_traceback(mode, ids, case_folder):
    results = run_children(mode, case_folder, ids)
    failures = []
    for case_id, r in results.items():
        ok = (r["code"] in (0, 2) and "Traceback" not in r["output"]
              and "internal error" not in r["output"])
        if ok and r["code"] == 2:
            ok = r["file"] in r["output"]          # the refusal names the file
        if ok and r["code"] == 0 and mode == "diagram":
            ok = r["wrote"]
        if not ok:
            failures.append(f"{described(case_id)}: exit {r['code']}: {r.get('output', r)!s:.2000}")
    assert not failures, "\n".join(failures)
    assert any(r["code"] == 0 for r in results.values()) and any(r["code"] == 2 for r in results.values())


# --- regressions of the bugs the fuzzing found -------------------------------------------------

def test_a_huge_duration_is_loaded_or_refused():
    try:
        load_scenario(default_scenario_path(), overrides=["{duration: 1.0e30}"])
    except ScenarioError:
        pass


def test_a_huge_payload_box_is_refused():
    with np.errstate(over="ignore"), pytest.raises(ScenarioError, match="payload.box"):
        load_scenario(default_scenario_path(), overrides=["{payload: {box: [1.0e308, 0.8, 0.3]}}"])


def test_a_huge_waypoint_with_the_qp_does_not_abort():
    import subprocess
    import sys
    code = ("from cdpr_drake.config import load_scenario, default_scenario_path, ScenarioError\n"
            "try:\n"
            "    load_scenario(default_scenario_path(), overrides=['{tension_method: qp, trajectory: "
            "[{time: 0.0, pose: [0, 0, 1, 0, 0, 0]}, {time: 2.0, pose: [0, 0, 1.0e308, 0, 0, 0]}]}'])\n"
            "except ScenarioError:\n"
            "    pass\n")
    child = subprocess.run([sys.executable, "-W", "ignore", "-c", code], capture_output=True, text=True,
                           timeout=300)
    assert child.returncode == 0, child.stderr[-1000:]


if __name__ == "__main__":
    import sys
    if sys.argv[1:2] == ["child"]:
        child_main(*sys.argv[2:5])
