"""Results folders: metrics.json, logs (.npz, CSV), resolved scenario, Table I text.

Every file is written atomically (temporary file in the same folder, then rename), so an
interrupted run never leaves a half-written result.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import re
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np

#: The paper's Table I (real CoGiRo), same rows and columns as `table_i`.
PAPER_TABLE_I = {
    "pd": {"max_pte_mm": 37.0, "max_ote_rad": 7.8e-3, "rms_pte_mm": 20.24, "rms_ote_rad": 2.1e-3},
    "feedforward": {"max_pte_mm": 24.0, "max_ote_rad": 4.1e-3, "rms_pte_mm": 7.02, "rms_ote_rad": 1.2e-3},
    "adaptive": {"max_pte_mm": 19.0, "max_ote_rad": 3.9e-3, "rms_pte_mm": 0.71, "rms_ote_rad": 8.7e-5},
}
COLUMN_TITLES = {"pd": "no feedforward", "feedforward": "feedforward", "adaptive": "adaptive",
                 "composite": "composite adaptive"}
ROWS = (("maximum PTE [mm]", "max_pte_mm"), ("maximum OTE [rad]", "max_ote_rad"),
        ("RMS PTE [mm]", "rms_pte_mm"), ("RMS OTE [rad]", "rms_ote_rad"))


_UMASK = os.umask(0o022)
os.umask(_UMASK)  # read once (os.umask can only be read by setting it)


def write_atomic(path: Path, data: bytes | str) -> None:
    """Writes ``data`` to ``path`` through a temporary file, flushed to disk, and a rename: after
    a crash or a power cut the file is the old one or the whole new one, never a torn mix."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp's 0600 would make results private
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_json(path: Path, data: dict) -> None:
    write_atomic(path, json.dumps(_jsonable(data), indent=2, sort_keys=False) + "\n")


#: Default spacing of the samples kept in logs.npz and signals.csv [s]: every 5 ms holds a 60 s
#: adaptive run in ~12 MB (every logged sample, 1 ms by default: ~55 MB) and still resolves the
#: 1 s pick and drop transients; `write_logs(full=True)` keeps every sample.
SAVED_PERIOD = 5e-3
#: zlib level of the deflated members of logs.npz: level 1 compresses these float64 logs as well
#: as numpy's default 6 in half the time (benchmarks/results_io.py).
NPZ_COMPRESSION = 1
#: A member of logs.npz is deflated only when a sample of it shrinks at least this much (times,
#: counters, the desired trajectory, the payload: 2-200x); measured signals (1.1-1.4x) are
#: stored, since deflating them costs ~20 ms per MB for a fifth of their size.
NPZ_DEFLATE_RATIO = 1.5


def saved_rows(count: int, logging_period: float, *, full: bool = False) -> np.ndarray:
    """Indices of the logged samples written out: every k-th, k = SAVED_PERIOD / logging_period
    rounded (1 with ``full`` or when logging is already that sparse), and always the last."""
    step = 1 if full else max(1, int(round(SAVED_PERIOD / logging_period)))
    rows = np.arange(0, count, step)
    return rows if count == 0 or rows[-1] == count - 1 else np.append(rows, count - 1)


def _deflate_ratio(data, pieces: int = 8, size: int = 4096) -> float:
    """How much zlib (level `NPZ_COMPRESSION`) shrinks ``pieces`` blocks of ``size`` bytes spread
    evenly over ``data`` (all of it when shorter)."""
    if len(data) > pieces * size:
        step = len(data) // pieces
        data = b"".join(data[k * step:k * step + size] for k in range(pieces))
    return len(data) / max(1, len(zlib.compress(data, NPZ_COMPRESSION)))


def npz_bytes(arrays: dict, level: int = NPZ_COMPRESSION, min_ratio: float = NPZ_DEFLATE_RATIO) -> bytes:
    """An ``np.load``-able .npz of ``arrays`` (NAME.npy members): each member deflated at zlib
    ``level`` when a sample of it shrinks by ``min_ratio`` or more (0: every member), else
    stored (every member with ``level`` 0)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, value in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
            data = member.getbuffer()
            deflate = level > 0 and (min_ratio <= 0 or _deflate_ratio(data) >= min_ratio)
            archive.writestr(name + ".npy", data, compresslevel=level,
                             compress_type=zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED)
    return buffer.getvalue()


def write_logs(folder: Path, logs: dict, *, logging_period: float, full: bool = False,
               csv: bool = False) -> int:
    """``logs.npz`` with every signal (``NAME_t``, ``NAME``), the samples of `saved_rows`, exact
    (float64, as logged), and with ``csv`` ``signals.csv`` of the main ones at the same samples.
    Returns the number of samples written."""
    count = len(logs["pose"][0])
    rows = saved_rows(count, logging_period, full=full)
    pick = (lambda a: a) if len(rows) == count else (lambda a: a[rows])
    arrays = {}
    for name, (t, values) in logs.items():
        arrays[f"{name}_t"], arrays[name] = pick(t), pick(values)
    write_atomic(folder / "logs.npz", npz_bytes(arrays))
    if csv:
        write_atomic(folder / "signals.csv", signals_csv({name: (arrays[f"{name}_t"], arrays[name])
                                                         for name in logs}))
    return len(rows)


def signals_csv(logs: dict) -> str:
    """CSV text of time, pose, desired pose, the controller's pose estimate, tensions and motor
    torques, one row per sample."""
    t, pose = logs["pose"]
    columns = [("t", t[:, None])]
    for name, labels in (("pose", ("x", "y", "z", "phi", "theta", "psi")),
                         ("pose_desired", ("x_d", "y_d", "z_d", "phi_d", "theta_d", "psi_d")),
                         ("pose_estimate", ("x_hat", "y_hat", "z_hat", "phi_hat", "theta_hat", "psi_hat"))):
        columns.append((",".join(labels), logs[name][1]))
    m = logs["tensions"][1].shape[1]
    columns.append((",".join(f"t{i + 1}" for i in range(m)), logs["tensions"][1]))
    columns.append((",".join(f"tau{i + 1}" for i in range(m)), logs["motor_torque"][1]))
    n = min(len(c[1]) for c in columns)
    header = ",".join(c[0] for c in columns)
    body = np.hstack([c[1][:n] for c in columns])
    text = io.StringIO()
    np.savetxt(text, body, delimiter=",", header=header, comments="", fmt="%.9g")
    return text.getvalue()


def _fmt(key: str, value) -> str:
    if value is None:
        return "-"
    return f"{value:.2f}" if key.endswith("_mm") else f"{value:.2e}"


def table_i(results: dict, *, estimated: bool = False, paper: bool = True) -> str:
    """Table I analogue: rows max/RMS PTE/OTE, columns per controller, the paper's value beside
    (``paper``: only meaningful for the CoGiRo robot)."""
    names = [n for n in ("pd", "feedforward", "adaptive") if n in results] + [
        n for n in results if n not in ("pd", "feedforward", "adaptive")]
    prefix = "est_" if estimated else ""
    titles = [COLUMN_TITLES.get(n, n) for n in names]
    # a sub-column per value (sim, and paper beside it), wide enough for the longest title
    parts = 2 if paper else 1
    sub = max(13 if paper else 16, -(-(max(map(len, titles), default=0) + 2) // parts))
    head = f"{'error type':<20}" + "".join(f"{title:>{parts * sub}}" for title in titles)
    lines = [head, f"{'':<20}" + "".join(f"{'sim':>{sub}}{'paper':>{sub}}" if paper else f"{'sim':>{sub}}"
                                         for _ in names)]
    for label, key in ROWS:
        cells = ""
        for n in names:
            sim = results[n].get(prefix + key)
            if paper:
                cells += f"{_fmt(key, sim):>{sub}}{_fmt(key, PAPER_TABLE_I.get(n, {}).get(key)):>{sub}}"
            else:
                cells += f"{_fmt(key, sim):>{sub}}"
        lines.append(f"{label:<20}" + cells)
    return "\n".join(lines)


# --- diagram graphs -------------------------------------------------------------------------

# (``clusters123in``/``out``: the port clusters of a nested Diagram, e.g. TrajectorySource)
_DOT_ID = re.compile(r"(?<![\w])(digraph _|clusters|cluster|s|_)(\d+)(?=[\s:\[{a-z_]|$)", re.MULTILINE)
_DOT_EDGE = re.compile(r"^\S+ -> \S+.*$")


def normalize_dot(dot_text: str) -> str:
    """DOT of `Diagram.GetGraphvizString` made the same on every run of the same code.

    Drake names nodes and clusters by system ids (``s123``, ``cluster45diagram``, ``_45_u0``),
    which count every system created in the process, and lists edges in an order that varies
    between runs. Ids are renumbered by first appearance (1, 2, ...) and each block of
    consecutive edge lines is sorted. The one function used by the exporter (`graphviz_dot`,
    ``cdpr-drake diagram``, ``tools/update_diagrams.py``) and by the test of ``diagrams/``.
    """
    ids: dict = {}

    def renumber(match):
        number = ids.setdefault(match.group(2), str(len(ids) + 1))
        return match.group(1) + number

    lines = _DOT_ID.sub(renumber, dot_text).split("\n")
    out, edges = [], []
    for line in lines + [None]:
        if line is not None and _DOT_EDGE.match(line):
            edges.append(line)
            continue
        out.extend(sorted(edges))
        edges = []
        if line is not None:
            out.append(line)
    return "\n".join(out)


def graphviz_dot(diagram) -> str:
    """The normalised DOT of a Drake diagram (`normalize_dot` of ``GetGraphvizString()``)."""
    return normalize_dot(diagram.GetGraphvizString())


def dot_digest(dot_text: str) -> str:
    """sha256 of DOT text (recorded in the SVG rendered from it)."""
    return hashlib.sha256(dot_text.encode()).hexdigest()


_SVG_SOURCE = re.compile(rb"<!-- cdpr-drake: rendered from DOT sha256 ([0-9a-f]{64}) -->")


def svg_with_source(svg: bytes, dot_text: str) -> bytes:
    """``svg`` (Graphviz's output) with a comment recording the sha256 of the DOT it was
    rendered from, so a test can tell a stale SVG without comparing Graphviz versions' output."""
    comment = f"<!-- cdpr-drake: rendered from DOT sha256 {dot_digest(dot_text)} -->\n".encode()
    head, sep, rest = svg.partition(b"?>\n")  # after the XML declaration, when there is one
    return head + sep + comment + rest if sep else comment + svg


def svg_source_digest(svg: bytes) -> str | None:
    """The DOT sha256 recorded by `svg_with_source`, or None."""
    match = _SVG_SOURCE.search(svg)
    return match.group(1).decode() if match else None
