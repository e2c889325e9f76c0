"""Reading a user's input file: a regular file, of a bounded size, UTF-8 text; anything
else is a one-line ParameterError naming the file (never a traceback, never reading
/dev/zero until memory runs out)."""

from __future__ import annotations

import stat
from pathlib import Path

from pneumadrive.errors import ParameterError

#: the most a bench or scenario file, and a flow map, may hold [bytes]
TOML_LIMIT = 1_000_000
MAP_LIMIT = 100_000_000


def _size(n: int) -> str:
    return f"{n / 1e6:g} MB"


def check_file(path: Path, what: str, limit: int) -> None:
    """A regular file of at most ``limit`` bytes, or a one-line error."""
    try:
        st = path.stat()
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ParameterError(f"{path}: {kind}; the {what} must be a file")
    if st.st_size > limit:
        raise ParameterError(f"{path}: {_size(st.st_size)}, more than a {what} may hold "
                             f"({_size(limit)}); is it the right file?")


def read_text(path: str | Path, what: str, limit: int = TOML_LIMIT) -> str:
    """The text of a user's file (UTF-8), checked as :func:`check_file` says."""
    path = Path(path)
    check_file(path, what, limit)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    if len(data) > limit:  # it grew since the check
        raise ParameterError(f"{path}: more than a {what} may hold ({_size(limit)})")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not UTF-8 text (byte {exc.start} is "
                             f"0x{data[exc.start]:02x}); a {what} is UTF-8 text") from None
