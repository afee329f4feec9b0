"""MkDocs hooks of the documentation site (mkdocs.yml `hooks:`).

The nav of mkdocs.yml names the pages in their reading order, some of which other changes add
(a study, a theory page). `on_config` keeps the nav honest about what exists: an entry whose
page is not in docs/ is dropped (mkdocs --strict would refuse it), and every page of the
folders listed in `OPEN_SECTIONS` that the nav does not name yet is appended to its section
under its first heading, so a new study or theory page is listed without an edit here.
"""

from __future__ import annotations

from pathlib import Path

#: nav section title -> the docs/ folder whose every page belongs to it
OPEN_SECTIONS = {"Studies": "studies", "Theory": "theory"}


def _title(page: Path) -> str:
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    return page.stem.replace("_", " ").capitalize()


def _prune(entries, docs: Path):
    """The nav without the entries whose page does not exist (and without emptied sections)."""
    kept = []
    for entry in entries:
        (title, value), = entry.items() if isinstance(entry, dict) else ((None, entry),)
        if isinstance(value, list):
            value = _prune(value, docs)
            if value:
                kept.append({title: value})
        elif "://" in value or (docs / value).is_file():
            kept.append(entry)
    return kept


def _named(entries) -> set[str]:
    names = set()
    for entry in entries:
        value = next(iter(entry.values())) if isinstance(entry, dict) else entry
        names |= _named(value) if isinstance(value, list) else {value}
    return names


def on_config(config, **kwargs):
    docs = Path(config["docs_dir"])
    nav = config["nav"]
    named = _named(nav)
    for entry in nav:
        (title, value), = entry.items() if isinstance(entry, dict) else ((None, None),)
        folder = OPEN_SECTIONS.get(title)
        if folder is None or not isinstance(value, list):
            continue
        for page in sorted((docs / folder).glob("*.md")):
            path = page.relative_to(docs).as_posix()
            if path not in named:
                value.append({_title(page): path})
    config["nav"] = _prune(nav, docs)
    return config
