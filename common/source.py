"""Reading a model file's text safely: what kind of file it is, its size, its encoding and
the nesting depth of its TOML values, each refused with a message before anything is parsed.

Only regular files are read: a directory, a device (``/dev/null``), a socket or a named pipe
(FIFO) is refused by what it is, and a FIFO is never opened (opening one for reading waits
for a writer). Files above ``MAX_FILE_BYTES`` are refused before they are read. Text must be
UTF-8 (a UTF-8 byte-order mark is allowed); UTF-16/32 text and binary data (NUL bytes) are
named as such. Arrays and inline tables nested deeper than ``MAX_NESTING`` are refused before
the (recursive) TOML parser sees them.
"""
from __future__ import annotations

import json
import os
import re
import stat

from .errors import ModelError

MAX_FILE_BYTES = 64 * 2 ** 20   # a 50 000-disk chain is ~6 MB of TOML
MAX_NESTING = 32                # [ ] / { } levels; schema 1 needs at most 3

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))
_BOMS = ((b"\x00\x00\xfe\xff", "UTF-32"), (b"\xff\xfe\x00\x00", "UTF-32"),
         (b"\xfe\xff", "UTF-16"), (b"\xff\xfe", "UTF-16"))
# the tokens that matter for nesting: strings and comments (skipped whole, an unterminated
# one to the end of its line or of the text: the parser reports it) and brackets; possessive
# repeats (Python >= 3.11) keep every string linear, never quadratic
_TOKENS = re.compile(r'"""(?:[^"\\]++|\\.|"(?!""))*+(?:"""|\Z)'
                     r"|'''(?:[^']++|'(?!''))*+(?:'''|\Z)"
                     r'|"(?:[^"\\\n]++|\\.)*+"?'
                     r"|'[^'\n]*+'?|#[^\n]*+|[\[\]{}]", re.S)


def file_kind(mode: int) -> str | None:
    """'a directory', 'a named pipe (FIFO)', ... for a stat mode that is not a regular file
    (None for a regular file)."""
    for test, kind in _KINDS:
        if test(mode):
            return kind
    return None if stat.S_ISREG(mode) else "not a regular file"


def path_kind(path) -> str | None:
    """What ``path`` is when it exists but is not a regular file; None for a regular file or
    a path that does not exist (stat only: nothing is opened)."""
    try:
        return file_kind(os.stat(path).st_mode)
    except (OSError, ValueError):
        return None


def read_model_text(path) -> str:
    """The text of a model file (see the module docstring for what is refused)."""
    source = str(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ModelError(f"no such model file: {source}") from None
    except (OSError, ValueError) as exc:
        raise ModelError(f"cannot read model file: {getattr(exc, 'strerror', None) or exc}",
                         source=source) from None
    kind = file_kind(mode)
    if kind is not None:
        raise _not_a_file(kind, source)
    try:        # O_NONBLOCK: should the path have become a FIFO since the stat, never wait
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ModelError(f"cannot read model file: {exc.strerror}", source=source) from None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fd)
        kind = file_kind(st.st_mode)
        if kind is not None:
            raise _not_a_file(kind, source)
        if st.st_size > MAX_FILE_BYTES:
            raise _too_big(st.st_size, source)
        data = fh.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise _too_big(len(data), source)
    return decode_model_bytes(data, source)


def decode_model_bytes(data: bytes, source: str | None = None) -> str:
    """UTF-8 text (an optional UTF-8 BOM dropped); other encodings and binary data refused."""
    for bom, name in _BOMS:
        if data.startswith(bom):
            raise ModelError(f"the file is {name} text (byte-order mark); save it as UTF-8",
                             source=source)
    nul = data.find(b"\x00")
    if nul >= 0:
        raise ModelError(f"the file is binary, not TOML text (NUL byte at offset {nul})",
                         source=source)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ModelError(f"the file is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                         f"{exc.start}); save it as UTF-8", source=source) from None


def check_text(text: str, source: str | None = None) -> None:
    """Refuse text above the size limit or nested deeper than ``MAX_NESTING`` (before the
    recursive TOML parser could exhaust the stack)."""
    if len(text) > MAX_FILE_BYTES:
        raise _too_big(len(text), source, unit="characters")
    if text.count("[") + text.count("{") <= MAX_NESTING:
        return                  # cannot be deeper (C-speed; skips the scan of most files)
    depth = 0
    for tok in _TOKENS.finditer(text):
        c = tok.group()
        if c in "[{":
            depth += 1
            if depth > MAX_NESTING:
                line = text.count("\n", 0, tok.start()) + 1
                raise ModelError(f"line {line}: arrays or inline tables nested deeper than "
                                 f"{MAX_NESTING} levels (schema 1 needs at most 3); refused "
                                 "before parsing", source=source)
        elif c in "]}":
            depth = max(depth - 1, 0)


def _not_a_file(kind, source):
    extra = " (it is never opened: reading a FIFO waits for a writer)" if "FIFO" in kind else ""
    return ModelError(f"{source} is {kind}, not a model file: give a TOML file{extra}")


def _too_big(size, source, unit="bytes"):
    return ModelError(f"the file is too large: {size} {unit} (at most {MAX_FILE_BYTES} "
                      f"= {MAX_FILE_BYTES // 2 ** 20} MiB)", source=source)


def parse_json(text: str, source: str | None = None) -> dict:
    """The dict of a JSON model file (after ``check_text``): syntax errors with their line,
    duplicate keys, a top level that is not an object, and integers of more than 4000 digits
    are refused."""
    def pairs(items):
        out = {}
        for k, v in items:
            if k in out:
                raise ModelError(f"duplicate key {k[:40]!r} in a JSON object", source=source)
            out[k] = v
        return out

    try:
        data = json.loads(text, object_pairs_hook=pairs)
    except json.JSONDecodeError as exc:
        raise ModelError(f"JSON syntax error: {exc}", source=source) from None
    except RecursionError:
        raise ModelError("the JSON is nested too deeply to parse", source=source) from None
    except ValueError as exc:   # an integer of more than 4300 digits (Python's str limit)
        raise ModelError(f"a value cannot be read: {str(exc)[:200]}", source=source) from None
    if not isinstance(data, dict):
        raise ModelError(f"a JSON model file holds one object {{...}} (got "
                         f"{type(data).__name__})", source=source)
    return data
