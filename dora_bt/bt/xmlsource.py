"""XML with positions: every element knows its file, line and column, and every attribute
where its value starts, so that a problem (a bad literal, a script's syntax error) can be
reported as ``file:line:column``. Built on the standard library's expat parser."""

from __future__ import annotations

import re
import xml.parsers.expat
from dataclasses import dataclass, field


class XmlSyntaxError(Exception):
    def __init__(self, file: str, line: int, column: int, message: str):
        self.file, self.line, self.column, self.message = file, line, column, message
        super().__init__(f"{file}:{line}:{column}: malformed XML ({message})")


@dataclass
class Element:
    tag: str
    attrib: dict[str, str]
    file: str
    line: int
    column: int
    children: list["Element"] = field(default_factory=list)
    source: "Source | None" = field(default=None, repr=False)
    offset: int = 0  # byte offset of "<tag" in the file

    def get(self, name: str, default: str | None = None) -> str | None:
        return self.attrib.get(name, default)

    def where(self, attribute: str | None = None) -> tuple[str, int]:
        """``(file, line)`` of this element, or of one of its attributes."""
        if attribute is not None and self.source is not None:
            pos = self.source.attribute_value_start(self, attribute)
            if pos is not None:
                return self.file, self.source.line_col(pos)[0]
        return self.file, self.line

    def value_position(self, attribute: str, index: int) -> tuple[int, int]:
        """``(line, column)`` (1-based) of character ``index`` of an attribute's value."""
        if self.source is None:
            return self.line, self.column
        start = self.source.attribute_value_start(self, attribute)
        if start is None:
            return self.line, self.column
        return self.source.line_col(self.source.raw_index(start, index))


_ATTR = re.compile(rb"""([A-Za-z_:][-A-Za-z0-9_:.]*)\s*=\s*(["'])""")


class Source:
    """The raw bytes of one XML file, for positions."""

    def __init__(self, data: bytes, file: str):
        self.data, self.file = data, file
        self._line_starts = [0] + [m.end() for m in re.finditer(rb"\n", data)]
        self._attr_cache: dict[int, dict[str, int]] = {}

    def line_col(self, pos: int) -> tuple[int, int]:
        import bisect

        i = bisect.bisect_right(self._line_starts, pos) - 1
        return i + 1, pos - self._line_starts[i] + 1

    def attribute_value_start(self, element: Element, attribute: str) -> int | None:
        """Byte offset of the first character of ``attribute``'s value in ``element``'s start tag."""
        starts = self._attr_cache.get(element.offset)
        if starts is None:
            starts = {}
            pos = self.data.find(b" ", element.offset)  # after "<tag"
            end = self._tag_end(element.offset)
            while pos != -1 and pos < end:
                match = _ATTR.search(self.data, pos, end)
                if match is None:
                    break
                quote = match.group(2)
                close = self.data.find(quote, match.end(), end + 1)
                starts[match.group(1).decode("utf-8", "replace")] = match.end()
                pos = close + 1 if close != -1 else end
            self._attr_cache[element.offset] = starts
        return starts.get(attribute)

    def _tag_end(self, start: int) -> int:
        quote = None
        for i in range(start, len(self.data)):
            c = self.data[i : i + 1]
            if quote:
                if c == quote:
                    quote = None
            elif c in (b'"', b"'"):
                quote = c
            elif c == b">":
                return i
        return len(self.data)

    def raw_index(self, value_start: int, index: int) -> int:
        """Byte offset of decoded character ``index`` of a value starting at ``value_start``
        (an entity such as ``&amp;`` is one character of the value)."""
        pos = value_start
        for _ in range(index):
            if self.data[pos : pos + 1] == b"&":
                end = self.data.find(b";", pos)
                pos = end + 1 if end != -1 else pos + 1
            else:
                pos += 1
        return pos


def parse_xml(data: bytes, file: str) -> Element:
    """Parse ``data`` (the bytes of ``file``) into :class:`Element` s; raise XmlSyntaxError."""
    source = Source(data, file)
    parser = xml.parsers.expat.ParserCreate()
    stack: list[Element] = []
    roots: list[Element] = []

    def start(tag, attrib):
        element = Element(
            tag,
            dict(attrib),
            file,
            parser.CurrentLineNumber,
            parser.CurrentColumnNumber + 1,
            source=source,
            offset=parser.CurrentByteIndex,
        )
        (stack[-1].children if stack else roots).append(element)
        stack.append(element)

    def end(tag):
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        message = xml.parsers.expat.ErrorString(exc.code)
        raise XmlSyntaxError(file, exc.lineno, exc.offset + 1, message) from None
    return roots[0]
