"""Study files, read like the scenarios: typed dataclasses loaded by Drake's yaml_load_typed
(`config.load_typed`: unknown keys refused, each mistake naming the file and the field).

Two kinds, told apart by their keys: an ablation (``cases``: `AblationFile`, run by `fidelity`)
and a fit to Table I (``parameters`` and ``stages``: `FitFile`, run by `paper_fit`).
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import dataclasses
import typing
from pathlib import Path

from ..config import ScenarioError, load_typed

#: Table I's controllers in its column order.
CONTROLLERS = ("pd", "feedforward", "adaptive")
#: The errors a study can tabulate: the paper's encoder estimate or the true pose error.
ERROR_PREFIXES = {"encoder_estimate": "est_", "true_pose": ""}


class StudyError(ValueError):
    """A study file is refused (the message names the field, the value and what is allowed)."""


@dataclasses.dataclass
class CaseFile:
    """One case of an ablation: an effect at one level, as a scenario override text."""

    effect: str = ""
    level: str = ""
    # Layered on the base as --scenario-text is ("" for the reference, the base itself).
    text: typing.Optional[str] = None


@dataclasses.dataclass
class AblationFile:
    """An ablation: the base scenario, its controllers, the errors tabulated and the cases."""

    # A scenario file, relative to the study file.
    base: str = ""
    # Names of the base's controllers, run in every case.
    controllers: list[str] = dataclasses.field(default_factory=lambda: list(CONTROLLERS))
    # "encoder_estimate" (the paper's e_x = J^+ R e_q) or "true_pose".
    errors: str = "encoder_estimate"
    # The reference first (its text ""), then one case an effect and level.
    cases: list[CaseFile] = dataclasses.field(default_factory=list)
    # A fit file (relative to the study file) whose fitted values are layered on the base
    # before every case; the fit runs (or resumes) in OUT/fit. "": none.
    fit: str = ""
    # What is tabulated: "cells" (Table I's cells and their changes: ablation.csv/.md/.png) or
    # "final_mass_estimate" (the adaptive controller's estimate at the end: mass_estimates.md).
    table: str = "cells"


@dataclasses.dataclass
class ParameterFile:
    """One unknown of a fit: a scenario field (or a factor on the vector ``scales``)."""

    name: str = ""
    path: str = ""
    # Why the range is what it is (printed beside the fitted value).
    reason: str = ""
    # A log scale (refined by factors) or an integer (refined by 1); else linear.
    log: bool = False
    integer: bool = False
    grid: list[float] = dataclasses.field(default_factory=list)
    # [low, high]: the physically plausible range, never left.
    range: list[float] = dataclasses.field(default_factory=list)
    scales: list[float] = dataclasses.field(default_factory=list)
    # Its value in the stages before its own (none: the first grid value).
    start: typing.Optional[float] = None


@dataclasses.dataclass
class StageFile:
    """One stage of a fit: its controllers' cells, its parameters."""

    name: str = ""
    controllers: list[str] = dataclasses.field(default_factory=list)
    parameters: list[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class RefineFile:
    """The coordinate refinement after each stage's grid."""

    rounds: int = 2
    # The first refinement factor f of a log parameter.
    step: float = 1.5


@dataclasses.dataclass
class FitFile:
    """A fit to Table I: the base scenario, the errors, the parameters and the stages."""

    # A scenario file, relative to the study file; what is not fitted keeps its value there.
    base: str = ""
    # "encoder_estimate" (the paper's e_x = J^+ R e_q) or "true_pose".
    errors: str = "encoder_estimate"
    # The unknowns, each with its grid, its range and the reason for it.
    parameters: list[ParameterFile] = dataclasses.field(default_factory=list)
    # In order, each on its controllers' cells with the earlier stages' values fixed.
    stages: list[StageFile] = dataclasses.field(default_factory=list)
    refine: RefineFile = dataclasses.field(default_factory=RefineFile)


class StudyFile:
    """A read study file: ``path``, ``data`` (an `AblationFile` or a `FitFile`) and `refuse`."""

    def __init__(self, path: Path, data):
        self.path, self.data = Path(path), data

    def refuse(self, field: str, value, allowed: str):
        """Raises StudyError naming this file, ``field``, ``value`` and what is ``allowed``."""
        raise StudyError(f"{self.path}: {field} = {value!r}; {allowed}")

    def relative(self, field: str, name: str, what: str) -> Path:
        """The file ``name`` of ``field``, relative to the study file (StudyError if absent)."""
        found = self.path.parent / name
        if not (name and found.is_file()):
            self.refuse(field, name, f"{what} relative to the study file required")
        return found

    def errors(self) -> str:
        """The ``errors`` field, checked."""
        if self.data.errors not in ERROR_PREFIXES:
            self.refuse("errors", self.data.errors, f"one of {', '.join(ERROR_PREFIXES)} allowed")
        return self.data.errors


def read_study_file(path: str | Path, kind=None) -> StudyFile:
    """The study file ``path``, an ablation or a fit by its keys (or ``kind``, one of them,
    required); StudyError naming the field of any mistake."""
    import yaml
    path = Path(path)
    try:
        text = path.read_text()
        raw = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise StudyError(f"{path}: cannot be read as YAML ({' '.join(str(e).split())})") from None
    if not isinstance(raw, dict):
        raise StudyError(f"{path}: the file = {raw!r}; a mapping with `cases` (an ablation) or "
                         "`parameters` and `stages` (a fit to Table I) required")
    found = FitFile if {"parameters", "stages"} & set(raw) else AblationFile
    if found is FitFile and "cases" in raw:
        raise StudyError(f"{path}: `cases` beside `parameters`/`stages`; an ablation (cases) or a "
                         "fit (parameters, stages), one a file")
    if kind is not None and found is not kind:
        raise StudyError(f"{path}: a {'fit' if found is FitFile else 'ablation'} file; "
                         f"{'a fit (parameters, stages)' if kind is FitFile else 'an ablation (cases)'} required")
    try:
        return StudyFile(path, load_typed(found, text, str(path)))
    except ScenarioError as e:
        raise StudyError(str(e)) from None
