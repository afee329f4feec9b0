"""The documentation as a user reads it (issue 27): the site builds with ``mkdocs build
--strict``, every shell command of the README and of the tutorials runs, every Python block of
the tutorials runs, the tutorial notebook executes, the scenario reference is what its generator
gives, and the built front page renders in a browser.

How a page runs (`run_page`): in a fresh folder holding what a clone has at its top
(`scenarios/`, `examples/`, and `.venv` linked to the environment running the tests), the page's
``bash`` blocks run in order, each one bash script (``set -e``), then its ``python`` blocks run
as one program, as a reader pasting them into one session would (a ``title="FILE"`` block
shows FILE of the repository and is not run). A page asks for short runs itself, through
``--scenario-text '{duration: ...}'``; ``make`` runs in the checkout on the same interpreter,
with ``SCENARIO_TEXT`` shortening ``make demo`` and ``SITE`` putting the site in the folder.
The commands not run are `NOT_RUN`'s, each with its reason.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from conftest import find_program

from cdpr_drake.config.faults import FaultConfig
from cdpr_drake.config.scenario import DualSpaceCompositeAdaptiveConfig, Scenario

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
BIN = Path(sys.executable).parent
VENV = BIN.parent
NOTEBOOK = DOCS / "tutorials" / "realistic_plant.md"
#: Pages whose commands and code blocks are run: the README and the tutorials (the notebook's
#: page is run by nbclient, `test_notebook_runs`); the studies' commands are their 60 s runs.
PAGES = [ROOT / "README.md", DOCS / "getting_started.md"] + sorted(
    p for p in (DOCS / "tutorials").glob("*.md") if p != NOTEBOOK)
#: Commands of those pages that are not run, and why.
NOT_RUN = {
    "make test": "the test suite itself, which runs this test",
}
#: How long a page may take [s]: a runaway command fails its test instead of the suite's CI.
PAGE_TIMEOUT = 600

FENCE = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```\s*$", re.S | re.M)


def docs_extra(module: str):
    """Skips the test when a package of the `docs` extra is missing."""
    return pytest.importorskip(module, reason=f"{module} is not installed: it comes with the "
                               "`docs` extra (pip install -c constraints.txt -e '.[docs]', or "
                               "`make docs-env`)")


def blocks(page: Path) -> list[tuple[str, str, str]]:
    """(language, info string, text) of each fenced block of ``page``, in order."""
    return [(m.group(1), m.group(2).strip(), m.group(3)) for m in FENCE.finditer(page.read_text())]


def commands(script: str) -> list[str]:
    """The commands of a bash block: continuation lines joined, comments and blanks dropped."""
    joined = re.sub(r"\\\n\s*", " ", script)
    return [line.split(" #")[0].strip() for line in joined.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def workspace(tmp_path: Path) -> Path:
    """A folder that looks like the top of a clone to the documented commands."""
    for name in ("scenarios", "examples"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / ".venv").symlink_to(VENV)
    return tmp_path


def environment(folder: Path) -> dict:
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
               MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(
                   filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    env.pop("VIRTUAL_ENV", None)
    return env


#: A `make` for the documented commands: the checkout's Makefile on this interpreter, its
#: environment taken as installed, results and site in the page's folder.
MAKE = """make() {{ command make -C {root} -o {bin}/cdpr-drake -o {bin}/mkdocs BIN={bin} \\
    RESULTS="$PWD/results/demo" SITE="$PWD/site" SCENARIO_TEXT='{{duration: 1.0}}' "$@"; }}
"""


def run_page(page: Path, folder: Path) -> list[str]:
    """Runs ``page``'s bash blocks, then its Python blocks (module docstring); returns the
    commands run."""
    env = environment(folder)
    ran, python = [], []
    for language, info, text in blocks(page):
        if language == "bash":
            wanted = [c for c in commands(text) if c not in NOT_RUN]
            if not wanted:
                continue
            script = "set -euo pipefail\n" + MAKE.format(root=ROOT, bin=BIN) + "\n".join(wanted) + "\n"
            done = subprocess.run(["bash", "-c", script], cwd=folder, env=env, capture_output=True,
                                  text=True, timeout=PAGE_TIMEOUT)
            assert done.returncode == 0, (f"{page.name}: a command failed (exit {done.returncode}):\n"
                                          f"{script}\n--- stdout\n{done.stdout[-3000:]}\n--- stderr\n"
                                          f"{done.stderr[-3000:]}")
            ran += wanted
        elif language == "python" and "title=" not in info:
            python.append(text)
    if python:
        program = folder / f"{page.stem}_blocks.py"
        program.write_text("\n\n".join(python))
        done = subprocess.run([sys.executable, program.name], cwd=folder, env=env,
                              capture_output=True, text=True, timeout=PAGE_TIMEOUT)
        assert done.returncode == 0, (f"{page.name}: its Python blocks failed:\n--- stdout\n"
                                      f"{done.stdout[-3000:]}\n--- stderr\n{done.stderr[-3000:]}")
        ran.append(f"{len(python)} Python blocks")
    return ran


def test_readme_is_a_front_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    assert "## Quick start" in text and "make demo" in text and "make test" in text
    for link in re.findall(r"\]\((docs/[^)#]+)", text):
        assert (ROOT / link).is_file(), f"README links to {link}, which does not exist"
    for target in ("docs/tutorials/custom_controller.md", "docs/studies/table_i.md"):
        assert f"]({target})" in text, f"the front page has no link to {target}"


@pytest.mark.parametrize("page", [pytest.param(p, marks=pytest.mark.xdist_group(f"page {p.name}"))
                                  for p in PAGES], ids=lambda p: p.relative_to(ROOT).as_posix())
def test_page_runs(page, tmp_path):
    ran = run_page(page, workspace(tmp_path))
    assert ran, f"{page.name}: nothing to run"


def test_run_page_reports_a_failing_command(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("```bash\ncdpr-drake simulate scenarios/no_such_file.yaml --out results/x\n```\n")
    (tmp_path / "run").mkdir()
    with pytest.raises(AssertionError, match="exit 2"):
        run_page(page, workspace(tmp_path / "run"))


def test_scenario_reference_is_generated():
    done = subprocess.run([sys.executable, "tools/scenario_reference.py", "--check"], cwd=ROOT,
                          env=environment(ROOT), capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    page = (DOCS / "reference" / "scenario.md").read_text()
    for cls in (Scenario, FaultConfig, DualSpaceCompositeAdaptiveConfig):
        for field in dataclasses.fields(cls):
            row = next((line for line in page.splitlines() if line.startswith(f"| `{field.name}` |")), None)
            assert row is not None, f"{cls.__name__}.{field.name} is not on the page"
            assert not row.rstrip().endswith("|  |"), f"{cls.__name__}.{field.name} has no description"


@pytest.fixture(scope="module")
def built_site(tmp_path_factory):
    """(the mkdocs run, the site folder) of one ``mkdocs build --strict``."""
    docs_extra("mkdocs")
    docs_extra("material")
    docs_extra("mkdocstrings")
    site = tmp_path_factory.mktemp("site")
    done = subprocess.run([str(BIN / "mkdocs"), "build", "--strict", "--site-dir", str(site)],
                          cwd=ROOT, env=dict(environment(ROOT), NO_MKDOCS_2_WARNING="1"),
                          capture_output=True, text=True, timeout=PAGE_TIMEOUT)
    return done, site


def test_site_builds_strict(built_site):
    done, site = built_site
    assert done.returncode == 0, done.stderr[-4000:]
    assert (site / "index.html").is_file() and (site / "reference" / "scenario.html").is_file()
    api = (site / "reference" / "api.html").read_text()
    assert "compute_metrics" in api and "make_diagram" in api
    assert (site / "tutorials" / "realistic_plant.ipynb").is_file()


@pytest.mark.requires_program("chromium")
def test_front_page_renders_in_chromium(built_site, tmp_path):
    done, site = built_site
    if done.returncode != 0:
        pytest.skip("the site did not build (test_site_builds_strict says why)")
    shot = tmp_path / "front.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([find_program("chromium"), "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={profile}",
                        "--hide-scrollbars", f"--screenshot={shot}", "--window-size=1280,900",
                        (site / "index.html").as_uri()], capture_output=True, timeout=120)
    assert shot.is_file(), "Chromium wrote no screenshot"
    import numpy as np
    from matplotlib import image
    rgb = np.asarray(image.imread(str(shot)))[..., :3]
    header = rgb[:40].reshape(-1, 3)
    body = rgb[120:].reshape(-1, 3)
    indigo = np.array([0x40, 0x51, 0xb5]) / 255.0    # Material's primary colour: its CSS applied
    assert np.mean(np.abs(header - indigo).max(axis=1) < 0.08) > 0.5, "no themed header bar"
    dark = np.mean(body.max(axis=1) < 0.35)
    assert 0.005 < dark < 0.5, f"{dark:.3f} of the page is dark: no text, or not rendered"
    assert np.unique((body * 255).astype(int), axis=0).shape[0] > 50, "the page is nearly one colour"


@pytest.mark.xdist_group("notebook")
def test_notebook_is_paired_and_runs(tmp_path):
    jupytext = docs_extra("jupytext")
    nbformat = docs_extra("nbformat")
    nbclient = docs_extra("nbclient")
    docs_extra("ipykernel")
    paired = nbformat.read(NOTEBOOK.with_suffix(".ipynb"), as_version=4)
    text = jupytext.read(NOTEBOOK)
    assert [(c.cell_type, c.source) for c in paired.cells] == [(c.cell_type, c.source) for c in text.cells], \
        "realistic_plant.ipynb and .md differ: jupytext --sync docs/tutorials/realistic_plant.md"
    parameters = next(c for c in text.cells if c.cell_type == "code")    # the settings' cell
    assert "duration = " in parameters.source
    parameters.source = re.sub(r"duration = [\d.]+", "duration = 3.0", parameters.source)
    folder = workspace(tmp_path)
    env_before = dict(os.environ)
    os.environ.update(environment(folder))
    try:
        nbclient.NotebookClient(text, timeout=PAGE_TIMEOUT, kernel_name="python3",
                                resources={"metadata": {"path": str(folder)}}).execute()
    finally:
        os.environ.clear()
        os.environ.update(env_before)
    outputs = "".join(o.get("text", "") for c in text.cells if c.cell_type == "code" for o in c.outputs)
    assert "3 s simulated" in outputs and "true pose: max PTE" in outputs
    assert any("image/png" in o.get("data", {}) for c in text.cells for o in c.get("outputs", [])), \
        "the notebook drew no figure"
    assert (folder / "results" / "realistic_notebook" / "replay.html").is_file()


def test_nav_lists_the_pages_that_exist(tmp_path):
    """mkdocs.yml names pages other changes add: the hook drops those not there yet and appends
    the pages of Studies and Theory that the nav does not name, under their first heading."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import mkdocs_hooks
    finally:
        sys.path.remove(str(ROOT / "tools"))
    (tmp_path / "studies").mkdir()
    (tmp_path / "theory").mkdir()
    for name, text in (("index.md", "# Home\n"), ("studies/a.md", "# A\n"), ("studies/new.md", "# A new study\n"),
                       ("theory/eq.md", "intro\n\n# The equations\n")):
        (tmp_path / name).write_text(text)
    nav = [{"Home": "index.md"}, {"Studies": [{"A": "studies/a.md"}, {"Later": "studies/later.md"}]},
           {"Theory": []}, {"Gone": [{"X": "x.md"}]}, {"Drake": "https://drake.mit.edu"}]
    config = mkdocs_hooks.on_config({"docs_dir": str(tmp_path), "nav": nav})
    assert config["nav"] == [{"Home": "index.md"},
                             {"Studies": [{"A": "studies/a.md"}, {"A new study": "studies/new.md"}]},
                             {"Theory": [{"The equations": "theory/eq.md"}]},
                             {"Drake": "https://drake.mit.edu"}]
