"""Griffe extension of the API reference (``extensions:`` of mkdocstrings in mkdocs.yml).

The library's docstrings are hard-wrapped prose with one line per parameter or field
(``name: what it is, unit``) and, here and there, reStructuredText tables. Markdown would run those
lines together into one paragraph. This extension changes only how they render, never the source:

- an unindented line ``name: ...`` (also ``a, b: ...``, ``name (unit): ...``, ````name````: ...) after
  the summary becomes a list item, so that each parameter starts on its own line;
- a reStructuredText table (rows of ``=====``) becomes a preformatted block.

Indented blocks (Google-style ``Args:`` sections, code) are left alone.
"""
from __future__ import annotations

import re

import griffe

_ITEM = re.compile(r"^(``[^`]+``|[A-Za-z_][\w.]*(?:, ?[A-Za-z_][\w.]*)*)(?: \([^)]*\))?: \S")
_RST_RULE = re.compile(r"^=+( +=+)+\s*$")
_SECTION = re.compile(r"^[A-Z][a-z]+( [a-z]+)?:\s*$")   # "Args:", "Returns:", "Other parameters:"


def reformat(text: str) -> str:
    """The docstring ``text`` with parameter lines as list items and rst tables preformatted."""
    lines = text.splitlines()
    out: list[str] = []
    rst_rules = 0          # rule lines seen inside the current rst table (a table has 3)
    in_fence = False
    in_item = False
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith("```"):
            in_fence = not in_fence
            out.append(line)
            in_item = False
            continue
        if in_fence:
            out.append(line)
            continue
        if rst_rules == 0 and _RST_RULE.match(line):
            if out and out[-1].strip():
                out.append("")
            out.extend(["```text", line])
            rst_rules = 1
            in_item = False
            continue
        if rst_rules:
            out.append(line)
            if _RST_RULE.match(line):
                rst_rules += 1
                if rst_rules == 3:
                    out.extend(["```", ""])
                    rst_rules = 0
            continue
        if not stripped:
            out.append(line)
            in_item = False
            continue
        indented = line[:1] in (" ", "\t")
        m = _ITEM.match(line) if i > 0 and not indented and not _SECTION.match(line) else None
        if m:
            if not in_item and out and out[-1].strip():
                out.append("")
            name = m.group(1)
            if not name.startswith("``"):
                line = f"``{name}``" + line[len(name):]
            out.append("- " + line)
            in_item = True
            continue
        if in_item and not indented:
            if out[-1].rstrip().endswith(".") and stripped[:1].isupper():
                out.extend(["", line])  # a new sentence after a finished item: back to prose
                in_item = False
            else:
                out.append("  " + line)  # continuation of the item
            continue
        out.append(line)
        in_item = in_item and indented
    if rst_rules:                       # an unterminated table: close the block anyway
        out.append("```")
    return "\n".join(out)


class ParameterLines(griffe.Extension):
    """Applies :func:`reformat` to every docstring as it is loaded."""

    def on_object(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None and obj.docstring.value:
            obj.docstring.value = reformat(obj.docstring.value)
