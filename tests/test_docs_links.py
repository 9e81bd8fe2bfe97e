"""Offline link check of the documents: every relative link in README.md and docs/**/*.md
names a file of the repository, and every `#anchor` one of the target's headings (GitHub's
rule: lower case, punctuation other than `-` and `_` dropped, spaces to `-`, repeats numbered
`-1`, `-2`, ...). Links to other sites are not fetched."""

from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCUMENTS = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~)")


def _prose(text: str) -> list[str]:
    """The lines outside fenced code blocks."""
    lines, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line.strip()):
            fenced = not fenced
            continue
        if not fenced:
            lines.append(line)
    return lines


def anchors(path: pathlib.Path) -> set[str]:
    """GitHub's anchors of the headings of a Markdown file."""
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(path.read_text()):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        text = re.sub(r"`|\*\*|\*", "", m.group(1))
        slug = re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def links(path: pathlib.Path) -> list[str]:
    """The link targets of a Markdown file (outside code blocks and inline code)."""
    out = []
    for line in _prose(path.read_text()):
        line = re.sub(r"`[^`]*`", "", line)
        for m in LINK.finditer(line):
            out.append(m.group(1) or m.group(2))
    return out


def broken(path: pathlib.Path) -> list[str]:
    bad = []
    for target in links(path):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else (path.parent / file_part).resolve()
        if not dest.exists():
            bad.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target}: no heading #{anchor} in {dest.name}")
    return bad


def test_the_anchor_rule_on_headings_with_code_and_punctuation(tmp_path):
    md = tmp_path / "a.md"
    md.write_text("# The `netpocket-sim` command: one, two\n\n## Capture\n\n## Capture\n\n```\n# not a heading\n```\n")
    assert anchors(md) == {"the-netpocket-sim-command-one-two", "capture", "capture-1"}
    (tmp_path / "b.md").write_text(
        "[x](a.md#capture-1) [y](a.md#missing) [z](c.md) ![p](a.md) [w](https://e.org) `[q](d.md)`\n"
    )
    assert broken(tmp_path / "b.md") == ["a.md#missing: no heading #missing in a.md", "c.md: no such file"]


@pytest.mark.parametrize("doc", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(doc):
    assert broken(doc) == []
