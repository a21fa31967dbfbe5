"""Output paths a user names: checked before any work, written all together or not at all.

A command's outputs (``simulate --plot/--steps-csv/--render``, the folder
of ``reproduce`` and ``noise-study``) are staged in a hidden folder created
beside each target *before any work* (``.footplace-XXXXXXXX``, a short name,
so a target name of up to the filesystem's limit still fits), written there,
and moved into place with :func:`os.replace` only when every one of them was
written. Creating the staging folder and a probe file of the target's name
there is the check that the target can be written: it refuses a read-only
or pseudo filesystem (``/proc``), a name too long for the filesystem, a
missing parent; a symbolic link that does not resolve (a loop) and anything
in the target's place that is not a regular file (a device such as
``/dev/null``, a FIFO, a folder) are refused before that. A write that
fails (a full disk) is one :class:`~footplace.errors.ConfigError` line and
leaves no output of the command behind, not even those written before it.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NoReturn

from footplace.errors import ConfigError

__all__ = ["OutputFiles", "OutputFolder", "check_output_path", "default_mode"]

_STAGE_PREFIX = ".footplace-"
"""Prefix of the staging folders (short: the staged file keeps the target's own name)."""


def default_mode(mode: int) -> int:
    """``mode`` under the process umask (what ``open``/``mkdir`` would have given)."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def check_output_path(option: str, value) -> Path:
    """``value`` as a :class:`Path`, unless it cannot name an output (checked without following it).

    Refused: an empty name, a name the filesystem refuses to look up (too
    long, a loop in a parent), a symbolic link that does not resolve (a loop
    or a dangling link).

    Raises:
        ConfigError: naming ``option`` and ``value``.
    """
    if not isinstance(value, (str, os.PathLike)) or not str(value).strip():
        raise ConfigError(option, value, "is empty; give a path")
    path = Path(value)
    try:
        info = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return path  # the parent folder is checked by the caller
    except OSError as exc:
        raise ConfigError(option, str(value), f"cannot be used ({_reason(exc)})") from None
    if stat.S_ISLNK(info.st_mode):
        try:
            os.stat(path)
        except OSError as exc:
            raise ConfigError(
                option, str(value), f"is a symbolic link that does not resolve ({_reason(exc)})"
            ) from None
    return path


def _make_stage(option: str, value: str, folder: Path) -> Path:
    """A new private staging folder inside ``folder`` (the target's folder: same filesystem)."""
    try:
        return Path(tempfile.mkdtemp(prefix=_STAGE_PREFIX, dir=folder))
    except OSError as exc:
        raise ConfigError(
            option, value, f"cannot write there: folder {str(folder)!r} ({_reason(exc)})"
        ) from None


def _probe(option: str, value: str, staged: Path) -> None:
    """Create and remove ``staged``: its name must fit the filesystem of its target."""
    try:
        fd = os.open(staged, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        os.unlink(staged)
    except OSError as exc:
        raise ConfigError(option, value, f"cannot be written ({_reason(exc)})") from None


class OutputFiles:
    """The output files of one command, each staged beside its target and moved in together.

    Use as a context manager: :meth:`add` each output before any work (it
    checks the path and returns where to write it), :meth:`write` each after
    the work, then :meth:`commit`; leaving the block without a commit (an
    error, Ctrl-C) removes every staged file.
    """

    def __init__(self) -> None:
        self._entries: list[tuple[str, str, Path, Path]] = []  # (option, value, target, staged)
        self._stages: dict[Path, Path] = {}  # target folder → its staging folder

    def __enter__(self) -> OutputFiles:
        return self

    def __exit__(self, *exc) -> bool:
        self.discard()
        return False

    def add(
        self, option: str, value, *, suffixes: Iterable[str] | None = None, example: str = "", note: str = ""
    ) -> Path:
        """Check the output file ``value`` of ``option`` and return the staged path to write it to.

        Args:
            option: the option that names it (``--plot``), for messages.
            value: the path.
            suffixes: accepted endings (lower case, with the dot); None: any.
            example: a file name to suggest when ``value`` is a folder.
            note: what the ending means, for the message about a wrong one.

        Raises:
            ConfigError: empty, a folder, not a regular file, a missing or
                unwritable folder, a name the filesystem cannot hold, a
                wrong ending, or the path of another output of this command.
        """
        path = check_output_path(option, value)
        value = str(value)

        def fail(reason: str) -> NoReturn:
            raise ConfigError(option, value, reason)

        if path.is_dir():
            fail("is a directory; give a file name" + (f" such as {example}" if example else ""))
        if suffixes is not None:
            suffixes = tuple(suffixes)
            if path.suffix.lower() not in suffixes:
                fail(f"must end in {', '.join(suffixes)}" + (f" ({note})" if note else ""))
        if path.exists() and not path.is_file():
            fail("exists and is not a regular file")
        parent = path.parent
        if not parent.exists():
            fail(f"its folder {str(parent)!r} does not exist")
        if not parent.is_dir():
            fail(f"{str(parent)!r} is not a directory")
        for other, other_value, target, _ in self._entries:
            if os.path.abspath(target) == os.path.abspath(path):
                fail(f"is also the {other} file ({other_value!r})")
        key = Path(os.path.realpath(parent))
        if key not in self._stages:
            self._stages[key] = _make_stage(option, value, parent)
        staged = self._stages[key] / path.name
        _probe(option, value, staged)
        self._entries.append((option, value, path, staged))
        return staged

    def write(self, staged: Path, write: Callable[[Path], object]) -> None:
        """Run ``write(staged)``; an OSError (a full disk) is a ConfigError naming the output."""
        option, value = next((o, v) for o, v, _, s in self._entries if s == staged)
        try:
            write(staged)
        except OSError as exc:
            raise ConfigError(option, value, f"cannot write ({_reason(exc)}); nothing was written") from None

    def commit(self) -> list[Path]:
        """Move every staged file into place → the final paths (in the order added)."""
        for option, value, target, staged in self._entries:
            if not staged.exists():
                raise ConfigError(option, value, "was not written; nothing was written")
            if target.is_dir():
                raise ConfigError(option, value, "a folder is in its place now; nothing was written")
        for option, value, target, staged in self._entries:
            try:
                os.replace(staged, target)
            except OSError as exc:
                raise ConfigError(option, value, f"cannot move into place ({_reason(exc)})") from None
        self.discard()
        return [target for _, _, target, _ in self._entries]

    def discard(self) -> None:
        """Remove the staging folders and whatever is left in them."""
        for stage in self._stages.values():
            shutil.rmtree(stage, ignore_errors=True)
        self._stages.clear()


class OutputFolder:
    """A folder of outputs staged in a temporary folder beside (or inside) ``--out``.

    The staging folder is a hidden sibling of a new target (renamed onto it
    at the end), or a hidden folder inside an existing one (its files moved
    into place with :func:`os.replace`, after checking that none of them
    would land on a directory); the same filesystem either way, so every
    move is a rename. Construction checks the target and creates the staging
    folder, so an unusable target (a file, ``/dev/null``, a missing or
    read-only parent, a symbolic-link loop, a name too long) fails before any
    work. :meth:`commit` moves the staged files into place; a staged figure
    replaces that figure in the other ``figure_formats`` (``fig3.png``
    removes an older ``fig3.svg``), so a folder never mixes two runs'
    figures. :meth:`discard` removes whatever is left of the staging folder.

    Args:
        option, value: the option (``--out``) and the folder.
        figure_formats: the figure file endings (without the dot) one figure
            may have been written in.
    """

    def __init__(self, option: str, value, figure_formats: Iterable[str] = ()) -> None:
        self.option, self.value = option, str(value)
        self.target = check_output_path(option, value)
        self.figure_formats = tuple(figure_formats)
        if self.target.exists() and not self.target.is_dir():
            self._fail("exists and is not a directory")
        parent = self.target.parent
        if not self.target.is_dir():
            if not parent.exists():
                self._fail(f"its parent folder {str(parent)!r} does not exist")
            if not parent.is_dir():
                self._fail(f"{str(parent)!r} is not a directory")
        home = self.target if self.target.is_dir() else parent
        self.stage = _make_stage(option, self.value, home)
        if not self.target.is_dir():
            _probe(option, self.value, self.stage / self.target.name)

    def _fail(self, reason: str) -> NoReturn:
        raise ConfigError(self.option, self.value, reason)

    def write(self, write_files) -> list[Path]:
        """Stage what ``write_files(stage)`` writes, then :meth:`commit` it; a failed write is a ConfigError.

        ``write_files`` returns the paths it wrote inside the stage.
        """
        try:
            staged = write_files(self.stage)
        except OSError as exc:
            self._fail(f"cannot write ({_reason(exc)}); nothing written")
        return self.commit(staged)

    def _superseded(self, names) -> list[Path]:
        """Figures in the target that the staged ``names`` replace in another format."""
        stale = []
        for name in names:
            suffix = name.suffix.lower().lstrip(".")
            if suffix in self.figure_formats:
                for other in self.figure_formats:
                    old = self.target / name.with_suffix(f".{other}")
                    if other != suffix and old.is_file() and old.name not in {n.name for n in names}:
                        stale.append(old)
        return stale

    def commit(self, staged) -> list[Path]:
        """Move the ``staged`` files (paths inside :attr:`stage`) into the target → final paths."""
        names = [Path(p).relative_to(self.stage) for p in staged]
        try:
            if not self.target.exists():
                os.chmod(self.stage, default_mode(0o777))  # mkdtemp made it private
                os.rename(self.stage, self.target)
            else:
                for name in names:
                    if (self.target / name).is_dir():
                        self._fail(f"{str(self.target / name)!r} is a directory; nothing was written")
                for name in names:
                    os.replace(self.stage / name, self.target / name)
                for old in self._superseded(names):
                    old.unlink()
        except OSError as exc:
            self._fail(f"cannot move the outputs into place ({_reason(exc)})")
        return [self.target / name for name in names]

    def discard(self) -> None:
        """Remove the staging folder (a no-op after a commit that renamed it)."""
        if self.stage.exists() and self.stage != self.target:
            shutil.rmtree(self.stage, ignore_errors=True)
