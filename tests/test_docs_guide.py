"""The documentation reads as a user's guide.

- No page (README.md, every page under docs/) names an issue or a pull request, or tells
  the work's history ("this session"); what changed goes to CHANGELOG.md, measured results
  to docs/benchmarks.md.
- No docstring, string literal or comment under src/evogait/ and benchmarks/ names an
  issue either: the API reference renders the module docstrings, ``--help`` the help
  strings.
- Every guide page (docs/*.md, not the generated API reference) opens, after its title,
  with a short paragraph saying what it is for, and then something to try: a fenced code
  block (a command or a few lines of Python) before its first table and before its
  second ``##`` heading. README.md's snippets that a page includes (``--8<--``) count as
  part of that page.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
ALL_PAGES = sorted([README, *DOCS.rglob("*.md")])
GUIDE_PAGES = sorted(p for p in DOCS.glob("*.md"))
"""Pages that must open with a purpose and a "try it" block (docs/api/ is generated)."""

EXEMPT: dict[str, str] = {}
"""Guide pages exempt from the opening rule, each with its reason (none today)."""

PURPOSE_LINES = 6
"""At most this many lines of the opening paragraph: a purpose, not a report."""

ISSUE_WORD = re.compile(r"\b(?:issues?|pull requests?|PRs?)\s*#?\s*\d+", re.IGNORECASE)
"""Naming an issue: issue 23, issues 11 and 12, PR #4 (anywhere, code blocks included).
URLs of other projects' trackers (``.../issues/1000``) do not match."""

ISSUE_HASH = re.compile(r"(?<![\w&/.#-])#\d{1,4}(?![\w-])")
"""#23 in the prose; not #include, an anchor such as page.md#3-play or (#6-recording)."""

HISTORY = re.compile(r"\b(?:this|last|previous|earlier) session\b", re.IGNORECASE)
"""Work history in the prose."""

FENCE = re.compile(r"^\s*(```|~~~)")
SNIPPET = re.compile(r'^--8<-- "README\.md:(\w+)"\s*$', re.M)


def _strip_code(text: str) -> str:
    """The text outside fenced code blocks and inline code spans."""
    out, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            out.append("")
            continue
        out.append("" if fenced else re.sub(r"`[^`\n]*`", "``", line))
    return "\n".join(out)


def _with_snippets(text: str) -> str:
    """A page with README.md's sections that it includes put in their place."""
    readme = README.read_text(encoding="utf-8")

    def section(match: re.Match) -> str:
        name = match.group(1)
        start, end = f"<!-- --8<-- [start:{name}] -->", f"<!-- --8<-- [end:{name}] -->"
        return readme.split(start)[1].split(end)[0]

    return SNIPPET.sub(section, text)


def issue_mentions(text: str) -> list[str]:
    """Each line of ``text`` (outside code, but ``issue N`` anywhere) naming an issue."""
    hits = []
    prose = _strip_code(text).splitlines()
    for n, line in enumerate(text.splitlines()):
        plain = prose[n] if n < len(prose) else ""
        if ISSUE_WORD.search(line) or ISSUE_HASH.search(plain) or HISTORY.search(plain):
            hits.append(f"{n + 1}: {line.strip()[:100]}")
    return hits


def opening_problems(text: str) -> list[str]:
    """What keeps a page from opening with a purpose and something to try (empty: fine)."""
    text = re.sub(r"<!--.*?-->", "", _with_snippets(text), flags=re.S)
    lines = text.splitlines()
    while lines and not lines[0].strip():
        lines.pop(0)
    if not lines or not re.match(r"# \S", lines[0]):
        return ["no `# title` on the first line"]
    body = lines[1:]
    i = 0
    while i < len(body) and not body[i].strip():
        i += 1
    paragraph = []
    while i < len(body) and body[i].strip():
        paragraph.append(body[i])
        i += 1
    problems = []
    first = paragraph[0].lstrip() if paragraph else ""
    if not paragraph or re.match(r"(#|\||```|~~~|[-*+] |\d+\. |!\[|--8<--)", first):
        problems.append("no purpose paragraph right after the title")
    elif len(paragraph) > PURPOSE_LINES:
        problems.append(f"an opening paragraph of {len(paragraph)} lines (at most {PURPOSE_LINES})")
    h2 = 0
    for line in body:
        if FENCE.match(line):
            return problems
        if re.match(r"## ", line):
            h2 += 1
            if h2 == 2:
                return [*problems, "a second `##` heading before any code block"]
        if re.match(r"\s*\|.*\|\s*$", line):
            return [*problems, "a table before any code block"]
    return [*problems, "no code block to try"]


@pytest.mark.parametrize("page", ALL_PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_page_names_an_issue(page):
    assert issue_mentions(page.read_text(encoding="utf-8")) == []


@pytest.mark.parametrize("page", GUIDE_PAGES, ids=lambda p: p.name)
def test_every_page_opens_with_its_purpose_and_something_to_try(page):
    if page.name in EXEMPT:
        pytest.skip(EXEMPT[page.name])
    assert opening_problems(page.read_text(encoding="utf-8")) == []


def test_the_exemptions_are_pages():
    assert all((DOCS / name).is_file() and reason for name, reason in EXEMPT.items())


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("Issue 23's fast walk", True),
        ("the bars of issue 23", True),
        ("(issues 11 and 12)", True),
        ("fixed in #23.", True),
        ("see PR #4", True),
        ("Date of study: this session.", True),
        ("```toml\nx = 1  # issue 11's ranges\n```", True),
        ("the stock walk (pages 36-39), page 31, section 11", False),
        ("`#include <stdio.h>` and hold `#` while switching on", False),
        ("[step 3](hardware.md#3-play-from-the-pc), [x](#6-recording)", False),
        ("```c\n#define N 18\n```", False),
        ("its report (https://github.com/google-deepmind/mujoco_warp/issues/1000)", False),
        ("a tissue 3 mm thick, device sessions", False),
    ],
)
def test_the_issue_pattern(text, named):
    assert bool(issue_mentions(text)) == named


@pytest.mark.parametrize(
    ("text", "fine"),
    [
        ("# T\n\nWhat it is for.\n\n```bash\nevogait model\n```\n\n| a | b |\n", True),
        ("# T\n\nWhat it is for.\n\n## Try it\n\n```bash\nx\n```\n", True),
        ("# T\n\n## Try it\n\n```bash\nx\n```\n", False),  # no purpose
        ("# T\n\nWhat.\n\n| a | b |\n|---|---|\n\n```bash\nx\n```\n", False),  # table first
        ("# T\n\nWhat.\n\n## A\n\ntext\n\n## B\n\n```bash\nx\n```\n", False),
        ("# T\n\nWhat.\n\nNothing to type.\n", False),
        ("# T\n\n" + "long line\n" * 7 + "\n```bash\nx\n```\n", False),
    ],
)
def test_the_opening_rule(text, fine):
    assert (opening_problems(text) == []) == fine


SOURCE_FILES = sorted(
    [*(ROOT / "src" / "evogait").rglob("*.py"), *(ROOT / "benchmarks").glob("*.py")]
)
"""The code whose docstrings, help strings and printed labels users read (the API pages
render the module docstrings; ``--help`` shows the help strings)."""


def source_issue_mentions(path: Path) -> list[str]:
    """Each string literal or comment of a Python file naming an issue (``line: text``)."""
    text = path.read_text(encoding="utf-8")
    hits = []
    for node in ast.walk(ast.parse(text, filename=str(path))):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            for n, line in enumerate(node.value.splitlines()):
                if ISSUE_WORD.search(line) or HISTORY.search(line):
                    hits.append(f"{node.lineno + n}: {line.strip()[:100]}")
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT and (
            ISSUE_WORD.search(tok.string)
            or ISSUE_HASH.search(tok.string.lstrip("# "))
            or HISTORY.search(tok.string)
        ):
            hits.append(f"{tok.start[0]}: {tok.string.strip()[:100]}")
    return sorted(hits, key=lambda h: int(h.split(":")[0]))


def test_no_docstring_help_string_or_comment_names_an_issue():
    named = {
        str(p.relative_to(ROOT)): hits for p in SOURCE_FILES if (hits := source_issue_mentions(p))
    }
    assert named == {}
