"""Text the pack writes from what submissions control: one printable text per name, quoted words, safe CSV cells.

CSV cells a spreadsheet would run
---------------------------------
A student chooses their folder's name and writes their answers, and both end up in CSV files that an
instructor opens in a spreadsheet. A cell that begins with ``=``, ``+``, ``-``, ``@``, a tab or a
carriage return is a formula there (``=HYPERLINK(...)``, ``+cmd|' /C calc'!A0``). As OWASP's guidance
on CSV injection says, :func:`neutralise` puts an apostrophe before such a cell, which makes the
spreadsheet show it as text; a plain number (``-2``, ``-1.5e-3``) stays a number. :func:`restore`
takes exactly that apostrophe away again, so a round trip keeps every cell as written (``=x``,
``-2+3``, `` =cmd``, ``'=x``, ``-2``).

Names that are not valid UTF-8 (a folder unpacked from an archive with another encoding) are written
with their odd bytes as ``\\xNN`` escapes and a backslash of their own twice (:func:`printable`: no two
names print alike).
"""

from __future__ import annotations

import re

__all__ = ["neutralise", "restore", "printable", "quoted", "visible"]

_FORMULA = re.compile(r"^'*(=|[+\-@].|[\t\r])", re.S)  # a lone "-" (an LMS's "no date") is no formula
_NUMBER = re.compile(r"^-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def neutralise(cell):
    """The text of a CSV cell that no spreadsheet runs as a formula (see the module's notes).

    Examples
    --------
    >>> neutralise("=HYPERLINK(\\"http://x\\")"), neutralise("-2"), neutralise("-2+3"), neutralise("ann")
    ('\\'=HYPERLINK("http://x")', '-2', "'-2+3", 'ann')
    """
    text = printable(cell)
    return "'" + text if _FORMULA.match(text) and not _NUMBER.match(text) else text


def restore(cell):
    """The cell as it was before :func:`neutralise` (the inverse, for the pack's own files).

    Examples
    --------
    >>> all(restore(neutralise(x)) == x for x in ("=x", "-2+3", " =cmd", "'=x", "''@y", "-2", "'plain"))
    True
    """
    return cell[1:] if cell.startswith("'") and _FORMULA.match(cell[1:]) else cell


def printable(value):
    r"""``str(value)`` that can be written as UTF-8, one text per name: bytes that are not UTF-8 become ``\xNN``.

    The escape cannot collide with a name that holds those characters itself: a backslash of the name is
    written twice, so ``w\xff`` typed as four characters and ``w`` followed by the byte 0xFF stay two
    names. Records are keyed by these texts (grades.csv, the sheet, merged shards).

    Examples
    --------
    >>> typed, byte = "w\\xff", b"w\xff".decode("utf-8", "surrogateescape")
    >>> print(printable(typed), printable(byte), printable("plain é"))
    w\\xff w\xff plain é
    """
    text = str(value).replace("\\", "\\\\")
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def quoted(text, limit=200):
    r"""A submission's words, quoted for a reason or a message: control characters escaped, cut at ``limit``.

    Whatever a submission says (an exception's message, a file name, a plant's label, its kernel's last
    line) is shown as its own words, never as the grader's.

    Examples
    --------
    >>> print(quoted("grading stopped\nsee the instructor"))
    "grading stopped\nsee the instructor"
    """
    text = printable(text)
    cut = len(text) > limit
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[:limit])
    return '"' + text.replace('"', "'") + ('..."' if cut else '"')


def visible(text):
    r"""A name as an error message shows it: what does not show on a screen is written as ``\uXXXX``.

    Zero-width and other format characters, spaces other than the plain one, control characters and
    combining marks (the second half of a letter not in NFC) are made visible, so that two names that look
    alike can be told apart.

    Examples
    --------
    >>> print(visible("ann\u200b"), visible("Ane\u0301"), visible("plain é"))
    ann\u200b Ane\u0301 plain é
    """
    import unicodedata

    return "".join(c if c == " " or unicodedata.category(c)[0] not in "CMZ" else f"\\u{ord(c):04x}"
                   for c in printable(text))
