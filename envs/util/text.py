"""Text that comes from users' files, safe to print: quoting values in error messages and
checking names.

Error messages quote what they refuse with :func:`quote`: plain numbers (``1.99``, not
``np.float64(1.99)``), control characters escaped, long strings and big or deeply nested
containers cut short, so that a 100 MB header line or a YAML alias bomb never becomes a 100 MB
(or endless) message. Names that end up in tables, reports and terminals (scenario, family and
agent names) must pass :func:`check_name`: no control characters (an ANSI escape sequence in a
name would otherwise recolour or rewrite the user's terminal), no bidirectional overrides.

Text shown as it is (a file name in a message or a command's output) goes through
:func:`show`: control characters escaped, length bounded. Every washout-gym error passes its
message through :func:`safe_message` (:class:`~washout_gym.envs.util.errors.WashoutGymError`), so
no error, however it was built, carries an escape sequence or a megabyte of user text. Text
that goes into a Markdown report (a family, an agent or a scenario name, in a table cell or a
heading) goes through :func:`md_text` (Markdown, HTML and table pipes escaped) or
:func:`md_code` (an inline code span no backtick can end early).
"""

from __future__ import annotations

import reprlib
import unicodedata
from typing import Any

import numpy as np

MAX_QUOTE_CHARS = 200
"""Longest quotation of a value in an error message (characters)."""

MAX_NAME_CHARS = 200
"""Longest scenario / family / agent name."""

MAX_MESSAGE_CHARS = 4000
"""Longest error message (characters): a longer one keeps its start and end, the middle cut."""


class _Repr(reprlib.Repr):
    """``reprlib`` with plain numbers and a size summary for arrays."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel = 3
        self.maxdict = self.maxlist = self.maxtuple = self.maxset = 6
        self.maxfrozenset = self.maxdeque = self.maxarray = 6
        self.maxstring = 80
        self.maxlong = 40
        self.maxother = 80

    def repr1(self, x: Any, level: int) -> str:
        if isinstance(x, np.ndarray):
            if x.size <= 6 and x.dtype.kind in "biuf":
                return self.repr1(x.tolist(), level)
            return f"<array of shape {x.shape}, dtype {x.dtype}>"
        if isinstance(x, np.generic):
            x = x.item()
        if isinstance(x, float):
            return repr(x)
        return super().repr1(x, level)


_REPR = _Repr()


def quote(value: Any, limit: int = MAX_QUOTE_CHARS) -> str:
    """A short, printable quotation of ``value`` for an error message (see the module
    docstring); never longer than ``limit`` characters."""
    try:
        text = _REPR.repr(value)
    except Exception:  # a user object whose repr fails: name its type only
        text = f"<{type(value).__name__}>"
    text = escape_controls(text)
    if len(text) > limit:
        text = text[: max(limit - 4, 0)] + " ..."
    return text


def number(x: Any) -> str:
    """A number as plain text (``0.25``, ``1e+03``): ``format(float(x), 'g')``."""
    try:
        return format(float(x), ".6g")
    except (TypeError, ValueError):
        return quote(x)


def _is_control(ch: str) -> bool:
    cat = unicodedata.category(ch)
    # Cc: C0/C1 controls (ESC starts ANSI sequences); Cf includes the bidirectional overrides
    # and isolates that reorder what a terminal shows
    return cat == "Cc" or (cat == "Cf" and ch in _BIDI)


_BIDI = frozenset("\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


def escape_controls(text: str) -> str:
    r"""``text`` with control characters shown as ``\xNN`` / ``\uNNNN`` escapes."""
    if not any(_is_control(c) for c in text):
        return text
    return "".join((f"\\x{ord(c):02x}" if ord(c) < 256 else f"\\u{ord(c):04x}")
                   if _is_control(c) else c for c in text)


def show(value: Any, limit: int = MAX_QUOTE_CHARS) -> str:
    """``value`` as plain text (``str``, no quotes added: a file name, a name) for a message or
    a command's output: control characters escaped (:func:`escape_controls`), at most ``limit``
    characters (the middle of a longer text cut, so both ends of a path stay visible)."""
    try:
        text = escape_controls(str(value))
    except Exception:  # a user object whose str fails: name its type only
        text = f"<{type(value).__name__}>"
    return _cut(text, limit)


def _cut(text: str, limit: int) -> str:
    if len(text) <= limit:
        return text
    mark = f" ...[{len(text) - limit} characters cut]... "
    keep = max(limit - len(mark), 8)
    head = (keep * 3) // 4
    return text[:head] + mark + text[len(text) - (keep - head):]


def safe_message(text: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    r"""An error message safe to print on a terminal: control characters other than newline
    and tab escaped (an ANSI sequence from a file name or a header line is shown, never
    obeyed), at most ``limit`` characters. Idempotent."""
    if any(_is_control(c) and c not in "\n\t" for c in text):
        text = "".join((f"\\x{ord(c):02x}" if ord(c) < 256 else f"\\u{ord(c):04x}")
                       if _is_control(c) and c not in "\n\t" else c for c in text)
    return _cut(text, limit)


_MD_SPECIAL = frozenset("\\`*[]<>|~$!")


def md_text(value: Any, limit: int = MAX_NAME_CHARS) -> str:
    r"""``value`` as literal text in Markdown, in a table cell or a heading: the characters
    that make emphasis, links, images, HTML, code, math or a new table cell (``\\ ` * [ ] < >
    | ~ $ !``, ``_`` unless between two letters or digits, ``#`` at the start) escaped with a
    backslash, ``&`` as ``&amp;``, newlines as spaces, control characters escaped, at most
    ``limit`` characters (before escaping). ``x | **+99.9 %**`` stays that text in one cell,
    ``light_aircraft`` stays as it is."""
    text = show(value, limit).replace("\r", " ").replace("\n", " ")
    out = []
    for i, c in enumerate(text):
        if c == "&":
            out.append("&amp;")
        elif c in _MD_SPECIAL or (c == "#" and i == 0):
            out.append("\\" + c)
        elif c == "_" and not (0 < i < len(text) - 1 and text[i - 1].isalnum()
                               and text[i + 1].isalnum()):
            out.append("\\_")
        else:
            out.append(c)
    return "".join(out)


def md_code(value: Any, limit: int = MAX_QUOTE_CHARS) -> str:
    """``value`` as a Markdown inline code span (text shown as written, outside tables):
    delimited by more backticks than the text's longest run of them, newlines as spaces,
    control characters escaped, at most ``limit`` characters."""
    text = show(value, limit).replace("\r", " ").replace("\n", " ")
    run = longest = 0
    for c in text:
        run = run + 1 if c == "`" else 0
        longest = max(longest, run)
    fence = "`" * (longest + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def check_name(name: Any, what: str) -> str:
    """``name`` if it is a usable name (a non-empty string of at most
    :data:`MAX_NAME_CHARS` characters without control characters), else a ValueError whose
    message says which rule it breaks. Callers wrap it in their own error type."""
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{what} must be a non-empty string, got {quote(name)}")
    if len(name) > MAX_NAME_CHARS:
        raise ValueError(f"{what} {quote(name)} is {len(name)} characters long; at most "
                         f"{MAX_NAME_CHARS} are allowed")
    bad = sorted({c for c in name if _is_control(c)})
    if bad:
        raise ValueError(f"{what} {quote(name)} contains control character(s) "
                         f"{[escape_controls(c) for c in bad]} (e.g. an ANSI escape sequence); "
                         f"allowed: printable characters only")
    if name != name.strip():
        raise ValueError(f"{what} {quote(name)} has leading or trailing whitespace")
    return name
