"""The README and docs/: every relative link points somewhere, and every command in the README's
table answers ``--help``."""

import re
from pathlib import Path

import pytest

from vis2plan.cli import main

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _anchors(page: Path) -> set[str]:
    """GitHub's anchors of a page's headings (lower case, punctuation dropped, spaces as dashes)."""
    out, fence = set(), False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fence = not fence
        elif not fence and line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            out.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return out


def _prose(page: Path) -> str:
    """The page without its fenced blocks (code may hold brackets that are not links)."""
    return re.sub(r"^```.*?^```", "", page.read_text(), flags=re.S | re.M)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_point_somewhere(page):
    bad = []
    for target in LINK.findall(_prose(page)):
        if re.match(r"^[a-z]+:", target):  # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            bad.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(target)
    assert not bad, f"{page.name}: links to nowhere: {bad}"


def test_docs_pages_are_linked_from_the_readme():
    readme = _prose(ROOT / "README.md")
    unlinked = [p.name for p in PAGES[1:] if f"docs/{p.name}" not in readme]
    assert not unlinked, f"pages the README does not link: {unlinked}"


def test_readme_is_a_page():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250


def test_every_command_in_the_readme_table_answers_help(capsys):
    rows = re.findall(r"^\| `([a-z_-]+)` \|", (ROOT / "README.md").read_text(), flags=re.M)
    assert len(rows) >= 10
    for cmd in rows:
        try:
            code = main([cmd, "--help"])
        except SystemExit as e:  # argparse's own exit after printing the help
            code = e.code
        assert code == 0, cmd
        assert "usage" in capsys.readouterr().out, cmd
