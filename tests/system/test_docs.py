"""The documentation's own rules, read from the files (kernel tier: no world).

The README is the front door: at most 400 lines, a table of contents near the top that
links every section and shows, in its first screenful, how to run the demo, the tests,
an evolution, a NAO safely and a deployment; no results in it (its tables are reference
tables, named by their headers). Every page in docs/results/ names a command in a code
block and the commit that made it, and is listed in the results index; a superseded page
says so at its top. Every relative link in the README and docs/ resolves, anchors
included. No Python file cites a design document the repository does not have.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
RESULTS = DOCS / "results"
MAX_README_LINES = 400
#: The table of contents must end within this many lines: one screen of a terminal.
FIRST_SCREEN = 40
#: What a first reader must find in the table of contents.
MUST_FIND = ("make demo", "make test", "evolution", "NAO", "Deploy")
#: The only header cells a README table may have: reference and command tables. A table
#: of measured figures (a results table) has other headers, and belongs in docs/results/.
README_TABLE_HEADERS = frozenset(
    {"folder", "what it holds", "key", "what it does", "guard", "command", "flag", "meaning"}
)
#: A measured rate with its count, as results state them ("372/450 = 83 %").
RATE = re.compile(r"\d[\d,]*/\d[\d,]* = \d+ ?%")
COMMAND = re.compile(r"^\s*(dualsim-[a-z-]+|\.venv/bin/python|python|pytest|make) ", re.M)
#: A commit: 7 to 40 hex digits in backticks, or a word of them with a letter among digits.
COMMIT = re.compile(r"`[0-9a-f]{7,40}`|\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
SKIP_DIRS = {"node_modules", "build", "dist", "__pycache__"}


def markdown_pages() -> list[Path]:
    return [README, *sorted(DOCS.rglob("*.md"))]


def results_pages() -> list[Path]:
    return sorted(p for p in RESULTS.glob("*.md") if p.name != "README.md")


def slug(heading: str) -> str:
    """GitHub's anchor for a heading."""
    text = heading.strip().lower().replace("`", "")
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text("utf-8"), flags=re.S)
    return {slug(m) for m in re.findall(r"^#{1,6} (.+)$", text, re.M)}


def tables(text: str) -> list[list[str]]:
    """Each markdown table's header cells."""
    lines = text.splitlines()
    out = []
    for i, line in enumerate(lines[:-1]):
        first = i == 0 or not lines[i - 1].startswith("|")
        if first and line.startswith("|") and re.match(r"^\|[\s:|-]+\|$", lines[i + 1]):
            out.append([c.strip() for c in line.strip("|").split("|")])
    return out


def test_the_readme_is_at_most_400_lines():
    n = len(README.read_text("utf-8").splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines (at most {MAX_README_LINES})"


def test_the_readme_opens_with_a_table_of_contents_that_links_every_section():
    lines = README.read_text("utf-8").splitlines()
    start = lines.index("## Contents")
    end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("## "))
    assert end <= FIRST_SCREEN, f"the table of contents ends at line {end}"
    toc = "\n".join(lines[start:end])
    for what in MUST_FIND:
        assert what in toc, f"the table of contents does not mention {what!r}"
    linked = set(re.findall(r"\]\(#([^)]+)\)", toc))
    sections = {slug(line[3:]) for line in lines[end:] if line.startswith("## ")}
    assert sections - linked == set(), f"sections missing from the contents: {sections - linked}"
    assert linked - sections == set(), f"contents links with no section: {linked - sections}"


def test_the_readme_holds_no_results_table():
    text = re.sub(r"```.*?```", "", README.read_text("utf-8"), flags=re.S)
    found = tables(text)
    assert found, "the README's tables were not found (the parser is broken)"
    for header in found:
        other = [c for c in header if c.lower() not in README_TABLE_HEADERS]
        assert not other, (
            f"README table with header {header}: results go to docs/results/ "
            f"(reference tables' headers: {sorted(README_TABLE_HEADERS)})"
        )
    assert not RATE.search(text), f"a measured rate in the README: {RATE.search(text)[0]!r}"


@pytest.mark.parametrize("page", results_pages(), ids=lambda p: p.name)
def test_every_results_page_names_its_commands_and_commit(page):
    text = page.read_text("utf-8")
    blocks = re.findall(r"```(?:sh|bash)?\n(.*?)```", text, re.S)
    assert any(COMMAND.search(b) for b in blocks), f"{page.name}: no command in a code block"
    assert COMMIT.search(text), f"{page.name}: no commit hash (7+ hex digits)"
    assert re.match(r"# .*\b\d{4}-\d{2}-\d{2}\b", text), f"{page.name}: no dated title"
    assert page.name[:10] in text.splitlines()[0], f"{page.name}: title and file name disagree"
    if "Superseded" in text:
        head = "\n".join(text.splitlines()[:4])
        assert "Superseded by" in head, f"{page.name}: 'Superseded' not at the top"


def test_the_results_index_lists_every_page():
    index = (RESULTS / "README.md").read_text("utf-8")
    missing = [p.name for p in results_pages() if f"]({p.name})" not in index]
    assert not missing, f"docs/results/README.md does not list {missing}"


@pytest.mark.parametrize("page", markdown_pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
    text = re.sub(r"```.*?```", "", page.read_text("utf-8"), flags=re.S)
    broken = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue  # http:, https:, mailto:
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists() or (dest.suffix == ".md" and anchor and anchor not in anchors(dest)):
            broken.append(target)
    assert not broken, f"{page.relative_to(ROOT)}: broken links {broken}"


def test_no_python_file_cites_a_design_document_the_repository_lacks():
    cited = "DESIGN" + ".md"  # spelt apart, so this file does not cite it
    hits = []
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if not d.startswith(".") and d not in SKIP_DIRS]
        for name in files:
            if name.endswith(".py"):
                path = Path(folder, name)
                if cited in path.read_text("utf-8", errors="replace"):
                    hits.append(str(path.relative_to(ROOT)))
    assert not hits, f"these cite {cited}, which is not in the repository: {hits}"
