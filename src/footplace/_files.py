"""Reading user-named files safely: regular files only, bounded size, UTF-8.

A path a user names may be a FIFO (opening it for reading blocks until a
writer appears), a device such as ``/dev/zero`` (endless), a directory, or
a file of any size or encoding. :func:`read_text_file` opens without
blocking, refuses anything but a regular file, reads at most ``limit``
bytes and decodes strict UTF-8, so each of those cases is one
:class:`~footplace.errors.ScenarioError` line instead of a hang, a memory
blow-up or a traceback.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from footplace.errors import ScenarioError

__all__ = ["MAX_TEXT_FILE_BYTES", "read_text_file"]

MAX_TEXT_FILE_BYTES = 1 << 20
"""Largest text file read by default [bytes] (1 MiB; a shipped scenario is < 1 KiB)."""


def read_text_file(path, *, limit: int = MAX_TEXT_FILE_BYTES, what: str = "file") -> str:
    """The text of a regular UTF-8 file of at most ``limit`` bytes.

    Args:
        path: the file.
        limit: largest accepted size [bytes].
        what: what the file is, for messages (``"scenario file"``).

    Raises:
        ScenarioError: missing or unreadable, not a regular file (directory,
            FIFO, device), larger than ``limit``, or not valid UTF-8.
    """
    name = str(path)
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; regular files ignore it.
        fd = os.open(Path(path), os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ScenarioError(f"cannot read {what} {name!r}: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise ScenarioError(f"cannot read {what} {name!r}: {kind}")
        if info.st_size > limit:
            raise ScenarioError(f"{what} {name!r} is {info.st_size} bytes; the limit is {limit}")
        chunks, size = [], 0
        while size <= limit:  # read one byte past the limit to catch a file that grew
            chunk = os.read(fd, min(1 << 16, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limit:
            raise ScenarioError(f"{what} {name!r} is larger than the limit of {limit} bytes")
    except OSError as exc:
        raise ScenarioError(f"cannot read {what} {name!r}: {exc.strerror}") from None
    finally:
        os.close(fd)
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{what} {name!r} is not UTF-8 text (byte {exc.start}: {exc.object[exc.start : exc.start + 1]!r})"
        ) from None
