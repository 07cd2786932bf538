"""A small reader for RON (Rusty Object Notation), the text the engine stores its scenes in.

It turns a RON value into plain Python values, as far as that is reasonable:

=============================  ==============================================
RON                            Python
=============================  ==============================================
``(a: 1, b: x)``               ``{"a": 1, "b": "x"}``
``name(a: 1)`` (a variant or   ``{"name": "name", "a": 1}`` (``"variant"``
a named struct)                instead of ``"name"`` where a field is
                               itself called ``name``)
``name(1, 2)``                 ``{"name": "name", "values": [1, 2]}``
``name()``                     ``{"name": "name"}``
``(1, 2)``, ``[1, 2]``         ``[1, 2]``
``{"k": v}``                   ``{"k": v}`` (list keys become tuples)
``Some(x)``                    ``x`` (``Some(a, b)`` -> ``[a, b]``,
                               ``Some(k: v)`` -> ``{"k": v}``)
``None``, ``()``               ``None``
``true``, ``false``            ``True``, ``False``
a bare name (``cubic``)        ``"cubic"``
``1``, ``0x1f``, ``1e-5``      ``1``, ``31``, ``1e-05`` (``inf``, ``NaN``)
``"text"``, ``r#"raw"#``,      ``str``
``'c'``
=============================  ==============================================

Comments (``//`` and nested ``/* */``) and inner attributes (``#![enable(...)]``) are skipped.
The type name of a top-level struct (``Scene(...)``) is kept as any other name is.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List

__all__ = ["RonError", "loads"]


class RonError(ValueError):
    """The text is not RON that this reader understands; says where (line and column)."""

    def __init__(self, message: str, text: str, pos: int) -> None:
        line = text.count("\n", 0, pos) + 1
        col = pos - (text.rfind("\n", 0, pos) + 1) + 1
        super().__init__(f"RON, line {line}, column {col}: {message}")
        self.line = line
        self.column = col


_IDENT_START = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_")
_IDENT = _IDENT_START | set("0123456789")
_NUMBER_START = set("0123456789+-.")
_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "0": "\0", "\\": "\\", '"': '"', "'": "'"}


def loads(text: str) -> Any:
    """Parse one RON value (a whole scene, say) into Python values (see the module docs)."""
    p = _Parser(text)
    p.skip_attributes()
    value = p.value()
    p.ws()
    if p.pos != len(text):
        raise p.error("text after the value")
    return value


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.pos = 0

    def error(self, message: str) -> RonError:
        return RonError(message, self.text, self.pos)

    def peek(self) -> str:
        return self.text[self.pos] if self.pos < len(self.text) else ""

    def ws(self) -> None:
        """Skip white space and comments."""
        t = self.text
        while self.pos < len(t):
            c = t[self.pos]
            if c.isspace():
                self.pos += 1
            elif t.startswith("//", self.pos):
                end = t.find("\n", self.pos)
                self.pos = len(t) if end < 0 else end + 1
            elif t.startswith("/*", self.pos):
                depth, self.pos = 1, self.pos + 2
                while depth:
                    if self.pos >= len(t):
                        raise self.error("a /* comment is not closed")
                    if t.startswith("/*", self.pos):
                        depth, self.pos = depth + 1, self.pos + 2
                    elif t.startswith("*/", self.pos):
                        depth, self.pos = depth - 1, self.pos + 2
                    else:
                        self.pos += 1
            else:
                return

    def skip_attributes(self) -> None:
        while True:
            self.ws()
            if not self.text.startswith("#!", self.pos):
                return
            end = self.text.find("]", self.pos)
            if end < 0:
                raise self.error("an attribute #![...] is not closed")
            self.pos = end + 1

    def expect(self, c: str) -> None:
        self.ws()
        if self.peek() != c:
            found = repr(self.peek()) if self.peek() else "the end of the text"
            raise self.error(f"expected {c!r}, found {found}")
        self.pos += 1

    def ident(self) -> str:
        t = self.text
        start = self.pos
        if t.startswith("r#", self.pos) and self.pos + 2 < len(t) and t[self.pos + 2] in _IDENT_START:
            self.pos += 2
            start = self.pos
        while self.pos < len(t) and t[self.pos] in _IDENT:
            self.pos += 1
        return t[start : self.pos]

    def value(self) -> Any:
        self.ws()
        c = self.peek()
        if not c:
            raise self.error("expected a value, found the end of the text")
        if c == "(":
            return self.parenthesised(None)
        if c == "[":
            return self.sequence()
        if c == "{":
            return self.map()
        if c == '"':
            return self.string()
        if c == "r" and self.text.startswith(('r"', "r#\"", "r##"), self.pos):
            return self.raw_string()
        if c == "'":
            return self.char()
        if c in _NUMBER_START:
            return self.number()
        if c in _IDENT_START:
            name = self.ident()
            self.ws()
            if self.peek() == "(":
                return self.parenthesised(name)
            return _bare(name)
        raise self.error(f"unexpected {c!r}")

    def struct_ahead(self) -> bool:
        """Whether the next items are `name: value` pairs (a struct) rather than values."""
        save = self.pos
        try:
            self.ws()
            if self.peek() not in _IDENT_START:
                return False
            self.ident()
            self.ws()
            return self.peek() == ":" and not self.text.startswith("::", self.pos)
        finally:
            self.pos = save

    def parenthesised(self, name: str | None) -> Any:
        self.expect("(")
        if self.struct_ahead():
            fields: Dict[str, Any] = {}
            self.items(")", lambda: self._field(fields))
            if name is None or name == "Some":
                return fields
            key = "variant" if "name" in fields else "name"
            return {key: name, **fields}
        values: List[Any] = []
        self.items(")", lambda: values.append(self.value()))
        if name is None:
            return None if not values else values
        if name == "Some":
            if not values:
                raise self.error("Some() holds nothing")
            return values[0] if len(values) == 1 else values
        if not values:
            return {"name": name}
        return {"name": name, "values": values}

    def _field(self, fields: Dict[str, Any]) -> None:
        self.ws()
        key = self.ident()
        if not key:
            raise self.error("expected a field name")
        self.expect(":")
        fields[key] = self.value()

    def items(self, close: str, item: Any) -> None:
        """Comma-separated items up to `close` (a trailing comma allowed); eats `close`."""
        while True:
            self.ws()
            if self.peek() == close:
                self.pos += 1
                return
            item()
            self.ws()
            if self.peek() == ",":
                self.pos += 1
            elif self.peek() != close:
                found = repr(self.peek()) if self.peek() else "the end of the text"
                raise self.error(f"expected ',' or {close!r}, found {found}")

    def sequence(self) -> List[Any]:
        self.expect("[")
        values: List[Any] = []
        self.items("]", lambda: values.append(self.value()))
        return values

    def map(self) -> Dict[Any, Any]:
        self.expect("{")
        out: Dict[Any, Any] = {}

        def entry() -> None:
            k = _hashable(self.value())
            self.expect(":")
            out[k] = self.value()

        self.items("}", entry)
        return out

    def string(self) -> str:
        t = self.text
        self.pos += 1
        out: List[str] = []
        while True:
            if self.pos >= len(t):
                raise self.error("a string is not closed")
            c = t[self.pos]
            if c == '"':
                self.pos += 1
                return "".join(out)
            if c == "\\":
                out.append(self.escape())
            else:
                out.append(c)
                self.pos += 1

    def escape(self) -> str:
        t = self.text
        self.pos += 1
        c = t[self.pos : self.pos + 1]
        if c in _ESCAPES:
            self.pos += 1
            return _ESCAPES[c]
        if c == "x":
            code = t[self.pos + 1 : self.pos + 3]
            self.pos += 3
            return chr(int(code, 16))
        if c == "u" and t.startswith("u{", self.pos):
            end = t.find("}", self.pos)
            if end < 0:
                raise self.error("a \\u{...} escape is not closed")
            code = t[self.pos + 2 : end]
            self.pos = end + 1
            return chr(int(code, 16))
        raise self.error(f"unknown escape \\{c}")

    def raw_string(self) -> str:
        t = self.text
        self.pos += 1
        hashes = 0
        while self.peek() == "#":
            hashes += 1
            self.pos += 1
        if self.peek() != '"':
            raise self.error('expected " to open a raw string')
        self.pos += 1
        close = '"' + "#" * hashes
        end = t.find(close, self.pos)
        if end < 0:
            raise self.error("a raw string is not closed")
        s = t[self.pos : end]
        self.pos = end + len(close)
        return s

    def char(self) -> str:
        self.pos += 1
        if self.peek() == "\\":
            c = self.escape()
        else:
            c = self.peek()
            self.pos += 1
        if self.peek() != "'":
            raise self.error("a character literal is not closed")
        self.pos += 1
        return c

    def number(self) -> Any:
        t = self.text
        start = self.pos
        if self.peek() in "+-":
            self.pos += 1
        if self.peek() in _IDENT_START:  # -inf, +NaN
            word = self.ident()
            if word in ("inf", "NaN"):
                v = math.inf if word == "inf" else math.nan
                return -v if t[start] == "-" else v
            raise self.error(f"expected a number, found {t[start:self.pos]!r}")
        while self.pos < len(t) and (t[self.pos] in _IDENT or t[self.pos] == "."):
            # Exponent signs: 1e-5, 2E+3 (not in hex literals).
            self.pos += 1
            if (
                t[self.pos - 1] in "eE"
                and self.peek() in "+-"
                and not t[start:].lstrip("+-").lower().startswith("0x")
            ):
                self.pos += 1
        word = t[start : self.pos].replace("_", "")
        body = word.lstrip("+-")
        sign = -1 if word.startswith("-") else 1
        try:
            for prefix, base in (("0x", 16), ("0o", 8), ("0b", 2)):
                if body.lower().startswith(prefix):
                    return sign * int(body[2:], base)
            if any(ch in body for ch in ".eE") or body in ("inf", "NaN"):
                return float(word)
            # Integer type suffixes (1u8, 2i32) are not RON; plain digits are.
            return int(word)
        except ValueError:
            self.pos = start
            raise self.error(f"not a number: {word!r}") from None


def _bare(name: str) -> Any:
    if name == "true":
        return True
    if name == "false":
        return False
    if name == "None":
        return None
    if name == "inf":
        return math.inf
    if name == "NaN":
        return math.nan
    return name


def _hashable(v: Any) -> Any:
    if isinstance(v, list):
        return tuple(_hashable(x) for x in v)
    if isinstance(v, dict):
        return tuple(sorted((k, _hashable(x)) for k, x in v.items()))
    return v

