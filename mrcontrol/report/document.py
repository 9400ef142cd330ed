"""The report as a list of blocks, and its two renderers: Markdown and one HTML page.

A block is a small frozen dataclass that knows its Markdown (:meth:`markdown`) and its
HTML (:meth:`html`): :class:`Heading`, :class:`Paragraph`, :class:`Table` (rows may carry
an anchor that links point to), :class:`Image`, :class:`Items`. Text may hold three inline
spans, written as Markdown writes them: ```code```, ``**bold**`` and ``[text](#anchor)``;
the HTML renderer reads them with a small scanner (no regular expressions) and escapes
everything else with :func:`html.escape`.

Examples
--------
>>> print(to_markdown([Heading(1, "Report"), Table(("signal", "rms"), (("`q_C`", "0.54"),))]))
# Report
<BLANKLINE>
| signal | rms |
|---|---|
| `q_C` | 0.54 |
<BLANKLINE>
>>> inline_html("**2 of 3** agree: see [row 4](#published-4), `a<b`")
'<strong>2 of 3</strong> agree: see <a href="#published-4">row 4</a>, <code>a&lt;b</code>'
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["BLOCKS", "Heading", "Image", "Items", "Paragraph", "Table", "heading_jumps", "inline_html", "to_html",
           "to_markdown"]


def _spans(text: str) -> list[tuple[str, str, str]]:
    """``text`` as ``(kind, content, target)`` spans: ``plain``, ``code``, ``bold``, ``link``.

    An opening mark without its closing one is plain text.
    """
    spans: list[tuple[str, str, str]] = []
    plain: list[str] = []

    def flush() -> None:
        if plain:
            spans.append(("plain", "".join(plain), ""))
            plain.clear()

    i = 0
    while i < len(text):
        if text[i] == "`":
            end = text.find("`", i + 1)
            if end > i + 1:
                flush()
                spans.append(("code", text[i + 1:end], ""))
                i = end + 1
                continue
        elif text.startswith("**", i):
            end = text.find("**", i + 2)
            if end > i + 2:
                flush()
                spans.append(("bold", text[i + 2:end], ""))
                i = end + 2
                continue
        elif text[i] == "[":
            middle = text.find("](", i + 1)
            end = text.find(")", middle + 2) if middle > i else -1
            if middle > i and end > middle and "]" not in text[i + 1:middle]:
                flush()
                spans.append(("link", text[i + 1:middle], text[middle + 2:end]))
                i = end + 1
                continue
        plain.append(text[i])
        i += 1
    flush()
    return spans


def inline_html(text: str) -> str:
    """Escaped HTML of ``text`` with its ```code```, ``**bold**`` and ``[text](target)`` spans."""
    parts = []
    for kind, content, target in _spans(text):
        if kind == "code":
            parts.append(f"<code>{html.escape(content, quote=False)}</code>")
        elif kind == "bold":
            parts.append(f"<strong>{inline_html(content)}</strong>")
        elif kind == "link":
            parts.append(f'<a href="{html.escape(target)}">{inline_html(content)}</a>')
        else:
            parts.append(html.escape(content, quote=False))
    return "".join(parts)


@dataclass(frozen=True)
class Heading:
    """A heading of ``level`` 1 (the title) to 6."""

    level: int
    text: str

    def markdown(self) -> str:
        return "#" * self.level + " " + self.text

    def html(self) -> str:
        return f"<h{self.level}>{inline_html(self.text)}</h{self.level}>"


@dataclass(frozen=True)
class Paragraph:
    text: str

    def markdown(self) -> str:
        return self.text

    def html(self) -> str:
        return f"<p>{inline_html(self.text)}</p>"


@dataclass(frozen=True)
class Table:
    """A table; ``anchors``, if given, has one id (or ``""``) per row, which links ``(#id)`` reach."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    anchors: tuple[str, ...] = ()

    def _anchor(self, number: int) -> str:
        return self.anchors[number] if number < len(self.anchors) else ""

    def markdown(self) -> str:
        def line(cells: Iterable[str]) -> str:
            return "| " + " | ".join(str(cell).replace("|", "\\|") for cell in cells) + " |"

        rows = []
        for number, row in enumerate(self.rows):
            anchor = self._anchor(number)
            cells = list(row)
            if anchor and cells:  # raw HTML in Markdown: the target of a link to this row
                cells[0] = f'<a id="{html.escape(anchor)}"></a>{cells[0]}'
            rows.append(line(cells))
        return "\n".join([line(self.header), "|" + "---|" * len(self.header)] + rows)

    def html(self) -> str:
        head = "".join(f"<th>{inline_html(str(cell))}</th>" for cell in self.header)
        body = []
        for number, row in enumerate(self.rows):
            anchor = self._anchor(number)
            opening = f'<tr id="{html.escape(anchor)}">' if anchor else "<tr>"
            body.append(opening + "".join(f"<td>{inline_html(str(cell))}</td>" for cell in row) + "</tr>")
        return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


@dataclass(frozen=True)
class Image:
    src: str
    alt: str

    def markdown(self) -> str:
        return f"![{self.alt}]({self.src})"

    def html(self) -> str:
        return (f'<figure><img src="{html.escape(self.src)}" alt="{html.escape(self.alt)}">'
                f"<figcaption>{inline_html(self.alt)}</figcaption></figure>")


@dataclass(frozen=True)
class Items:
    """A bullet list; an item is a string or ``(text, sub-items)``."""

    items: tuple

    def _entries(self) -> list[tuple[str, tuple[str, ...]]]:
        return [(item, ()) if isinstance(item, str) else (item[0], tuple(item[1])) for item in self.items]

    def markdown(self) -> str:
        lines = []
        for text, sub in self._entries():
            lines.append(f"- {text}")
            lines += [f"  - {s}" for s in sub]
        return "\n".join(lines)

    def html(self) -> str:
        lines = []
        for text, sub in self._entries():
            inner = "<ul>" + "".join(f"<li>{inline_html(s)}</li>" for s in sub) + "</ul>" if sub else ""
            lines.append(f"<li>{inline_html(text)}{inner}</li>")
        return "<ul>" + "".join(lines) + "</ul>"


BLOCKS = (Heading, Paragraph, Table, Image, Items)


def _checked(blocks: Sequence) -> Sequence:
    for block in blocks:
        if not isinstance(block, BLOCKS):
            raise TypeError(f"not a report block: {block!r}")
    return blocks


def to_markdown(blocks: Sequence) -> str:
    """Markdown of ``blocks``."""
    return "\n\n".join(block.markdown() for block in _checked(blocks)) + "\n"


_STYLE = ("body{font-family:sans-serif;max-width:72em;margin:2em auto;padding:0 1em;line-height:1.4}"
          "table{border-collapse:collapse;margin:0.5em 0 1em}th,td{border:1px solid #bbb;padding:0.2em 0.5em;"
          "text-align:left;font-size:0.9em}th{background:#eee}code{background:#f4f4f4}img{max-width:100%}"
          "tr:target{background:#ffd}")


def to_html(blocks: Sequence, title: str, script: str = "") -> str:
    """A standalone HTML page of ``blocks`` (images are relative links), ``script`` (JavaScript) at its end."""
    body = "\n".join(block.html() for block in _checked(blocks))
    if script:
        body += f"\n<script>{script}</script>"
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{html.escape(title)}</title>\n'
            f"<style>{_STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n")


def heading_jumps(blocks: Sequence) -> list[str]:
    """The headings that go down more than one level below the one before (``[]`` when none).

    >>> heading_jumps([Heading(1, "a"), Heading(2, "b"), Heading(4, "c"), Heading(2, "d")])
    ['c']
    """
    jumps, level = [], 0
    for block in blocks:
        if isinstance(block, Heading):
            if block.level > level + 1:
                jumps.append(block.text)
            level = block.level
    return jumps
