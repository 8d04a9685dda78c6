"""Output files: checked before any work starts, written atomically, never over an input.

Every command that writes a file goes through this module. `check_output` runs before the
computation (so that a missing directory or a read-only file is reported at once, not after
minutes of solving) and refuses to write over an input file. `write_text` writes a
temporary file in the target's directory, flushes and fsyncs it, then renames it over the
target: an interrupted or failed command leaves the old file or none, never a partial one.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable

from symgame.errors import SymgameError


class OutputError(SymgameError):
    """An output file cannot be written (the message names the path and the reason)."""


def _same_file(a: str, b: str) -> bool:
    """Return whether paths ``a`` and ``b`` name the same existing file."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_output(path: str, inputs: Iterable[str] = ()) -> None:
    """Raise `OutputError` unless ``path`` can be written and is none of ``inputs``."""
    for source in inputs:
        if _same_file(path, source) or os.path.abspath(path) == os.path.abspath(source):
            raise OutputError(f"{path}: is the input file {source}; refusing to write over it "
                              f"(choose another output file)")
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise OutputError(f"{path}: directory {directory} does not exist")
    if os.path.lexists(path):
        info = os.stat(path) if os.path.exists(path) else os.lstat(path)
        if not stat.S_ISREG(info.st_mode):
            raise OutputError(f"{path}: exists and is not a regular file")
        # the mode bits too: the rename would replace a read-only file (even for root)
        if not os.access(path, os.W_OK) or not info.st_mode & 0o222:
            raise OutputError(f"{path}: the file is read-only")
    # the rename needs write access to the directory, even when the file itself exists
    if not os.access(directory, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: directory {directory} is not writable")


def write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file, fsync, rename).

    The new file keeps the permissions of the file it replaces (new files get the usual
    ``0o666`` less the umask). Raise `OutputError` naming ``path`` when writing fails.
    """
    directory = os.path.dirname(os.path.abspath(path))
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
        tmp = None
        _fsync_directory(directory)
    except OSError as err:
        raise OutputError(f"{path}: cannot write: {err.strerror or err}") from None
    finally:  # also on KeyboardInterrupt: the temporary file never stays behind
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _fsync_directory(directory: str) -> None:
    """Make the rename durable (not every file system lets a directory be fsynced)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
