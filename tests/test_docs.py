"""Citations of docs/ in the code resolve, and the code cites no notes outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(
    path
    for folder in ("rover_terrain_env", "optim", "validation", "tests", "benchmarks")
    for path in (ROOT / folder).rglob("*.py")
)
#: "docs/terrain.md §5.3", "docs/terrain.md §9.2, §14.1" or a bare "docs/vehicle.md"
CITATION = re.compile(r"docs/([a-z_]+\.md)((?:,? ?§\d+(?:\.\d+)*)*)")
SECTION = re.compile(r"§(\d+(?:\.\d+)*)")
#: notes that were never part of the repository
#: (any path: the repository's own pages have names of their own, so that a citation can
#: never be mistaken for one of these)
OUTSIDE_NOTES = re.compile(
    r"(?<![\w-])(crm|wheelopt-code|artcar|DESIGN|INTERFACES|ecosystem)\.md|paper-methods\.tex"
)


def section_numbers(doc: Path) -> set[str]:
    """Section numbers of a doc's numbered headings ("## 3. Title" -> "3", "### 3.2 ..")."""
    numbers = set()
    for line in doc.read_text().splitlines():
        if match := re.match(r"#{2,4} (\d+(?:\.\d+)*)\.? ", line):
            numbers.add(match.group(1))
    return numbers


def citations() -> list[tuple[str, str, str]]:
    """(source file, doc name, section or "") for every docs/ citation in the code."""
    found = []
    for path in SOURCES:
        for match in CITATION.finditer(path.read_text()):
            sections = SECTION.findall(match.group(2)) or [""]
            found += [(str(path.relative_to(ROOT)), match.group(1), s) for s in sections]
    return found


def test_the_code_cites_docs() -> None:
    assert len(citations()) > 40


@pytest.mark.parametrize(("source", "doc", "section"), citations())
def test_every_citation_resolves(source: str, doc: str, section: str) -> None:
    path = ROOT / "docs" / doc
    assert path.is_file(), f"{source} cites docs/{doc}, which does not exist"
    if section:
        assert section in section_numbers(path), f"{source} cites docs/{doc} §{section}"


def test_no_code_cites_notes_outside_the_repository() -> None:
    outside = [
        f"{path.relative_to(ROOT)}: {match.group(0)}"
        for path in SOURCES
        for match in OUTSIDE_NOTES.finditer(path.read_text())
    ]
    assert outside == []
