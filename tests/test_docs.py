"""The project documents itself: a short README whose links resolve, docs/ that name only
the repository's own files, and no text about how the project was made."""

from __future__ import annotations

import re

import pytest
from conftest import ROOT

pytestmark = pytest.mark.io  # input, output, what is printed: the native kernel only (.ci/run)

PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md"] + sorted((ROOT / "docs").glob("*.md"))
OUTSIDE = re.compile(r"CONTRACT\.md|DESIGN\.md|STYLE\.md|\.\./shared|\bpitfall \d|\bissue \d+"
                     r"|\bthis release\b|\blast release\b|\breviewers?\b|\bsessions?\b",
                     re.IGNORECASE)
"""Text about files outside the repository or about how it was made (not for users)."""


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    return "".join(c for c in text if c.isalnum() or c in "-_ ").replace(" ", "-")


def _anchors(page) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    found, seen = set(), {}
    for match in re.finditer(r"^#{1,6}\s+(.*)$", text, re.M):
        slug = _slug(match.group(1))
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        found.add(slug if count == 0 else f"{slug}-{count}")
    return found


def test_the_readme_is_a_short_users_page():
    # what it does and for whom, one figure, the two quick-start commands, a tour, links
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.encode()) <= 8000
    assert len(re.findall(r"!\[[^]]*\]\(results/[^)]+\.png\)", text)) == 1
    commands = re.findall(r"```sh\n(python3 -m venv .venv && [^\n]+)\n```", text)
    assert len(commands) == 2 and "optimize" in commands[0] and "pytest" in commands[1]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    for link in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", link) or link.startswith("mailto:"):
            continue
        path, _, fragment = link.partition("#")
        target = (page.parent / path).resolve() if path else page
        assert target.exists(), f"{page.name}: {link} does not exist"
        assert ROOT in target.parents or target == ROOT, f"{page.name}: {link} leaves the repo"
        if fragment and target.suffix == ".md":
            assert fragment in _anchors(target), f"{page.name}: no heading for #{fragment}"


def test_no_text_refers_outside_the_repository_or_to_how_it_was_made():
    sources = PAGES + sorted(ROOT.glob("optirotor/**/*.py")) + sorted(ROOT.glob("tests/*.py")) \
        + sorted(ROOT.glob("benchmarks/*")) + sorted(ROOT.glob("problems/*.toml"))
    found = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
             for p in sources if p.is_file() and p != ROOT / "tests" / "test_docs.py"
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             if OUTSIDE.search(line)]
    assert found == []
