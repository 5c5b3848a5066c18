"""The docs/ pages that the code cites exist, with the sections cited; nothing cites files that
live outside the repository (the design notes)."""
from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCES = sorted((REPO / "uwscene").rglob("*.py"))
TESTS = sorted(p for p in (REPO / "tests").rglob("*.py") if p.name != Path(__file__).name)
# "docs/hydro.md", "docs/hydro.md, section 2", "docs/frames.md sections 2 and 3", "..., s. 3"
CITE = re.compile(r"docs/([\w.-]+\.md)(?:,?\s+(?:sections?|s\.)\s+(\d+)(?:\s+and\s+(\d+))?)?")
OUTSIDE = re.compile(r"notes/|design\.md|notes section|the notes'|[\w-]+-(?:facts|format|gazebo)\.md|peers\.md")


def _citations(paths) -> list[tuple[Path, str, list[int]]]:
    out = []
    for p in paths:
        for m in CITE.finditer(p.read_text()):
            out.append((p, m.group(1), [int(g) for g in m.groups()[1:] if g]))
    return out


def _sections(page: Path) -> set[int]:
    return {int(m.group(1)) for m in re.finditer(r"^## (\d+)\.", page.read_text(), re.M)}


def test_cited_pages_and_sections_exist():
    cites = _citations(SOURCES + TESTS)
    assert len({page for _, page, _ in cites}) >= 6     # every subsystem page is cited somewhere
    for src, page, sections in cites:
        path = REPO / "docs" / page
        assert path.is_file(), f"{src.relative_to(REPO)} cites docs/{page}, which does not exist"
        missing = set(sections) - _sections(path)
        assert not missing, f"{src.relative_to(REPO)} cites docs/{page} section(s) {sorted(missing)}"


def test_docs_cross_references_exist():
    pages = sorted((REPO / "docs").glob("*.md"))
    for src, page, sections in _citations(pages):
        path = REPO / "docs" / page
        assert path.is_file() and set(sections) <= _sections(path), (src.name, page, sections)


def test_no_citation_of_files_outside_the_repository():
    for p in SOURCES + TESTS:
        for n, line in enumerate(p.read_text().splitlines(), 1):
            assert not OUTSIDE.search(line), f"{p.relative_to(REPO)}:{n} cites a file outside the repository: {line.strip()}"
