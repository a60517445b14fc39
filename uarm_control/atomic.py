"""Write files all-or-nothing: a temporary file in the same directory, then an atomic rename.

A reader (or a process that crashed half-way) never sees a partly written file under the final
name: it sees either the previous content or the new one.
"""
from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def fsync_directory(directory: Path) -> None:
    """Flush ``directory``'s entries (a rename inside it) to disk; a no-op where unsupported."""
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


@contextmanager
def atomic_path(path: Path | str, *, fsync: bool = True) -> Iterator[Path]:
    """Yield a temporary path next to ``path`` (its folder made if missing); on success rename it to
    ``path``.

    The temporary name keeps ``path``'s suffix (``.x.png.tmp-<pid>`` would confuse tools that
    pick a format from the suffix, so it is ``.<name>.tmp-<pid><suffix>``). On an exception
    the temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path
        Final file name.
    fsync
        Flush the file and the directory entry to disk before returning.

    Yields
    ------
    Path
        Where to write the content.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)  # the folder check_writable allowed to be made
    temporary = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        yield temporary
        if fsync:
            with open(temporary, "rb+") as handle:
                os.fsync(handle.fileno())
        os.replace(temporary, path)
        if fsync:
            fsync_directory(path.parent)
    finally:
        if temporary.exists():
            temporary.unlink()


def atomic_write_text(path: Path | str, text: str, *, fsync: bool = True) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_path(path, fsync=fsync) as temporary:
        temporary.write_text(text, encoding="utf-8")


def save_figure(figure, path: Path | str, *, dpi: int = 110) -> Path:
    """Save a matplotlib figure whole to ``path`` (parents created; see :func:`atomic_path`).

    ``figure`` needs only ``savefig`` (a ``matplotlib.figure.Figure`` with a canvas); the format
    follows ``path``'s suffix.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=dpi)
    return path


def check_writable(path: Path | str, *, directory: bool = False) -> Path:
    """Check, before any work, that ``path`` (a file, or with ``directory`` a folder) can be written:
    a probe file is created and removed in its folder, or in the nearest existing ancestor when the
    folder is still to be made (permission bits say nothing for root or on /proc). Nothing is left
    behind. A tool calls it on every output path first, so bad input fails at once, naming the path,
    not after minutes of work naming a temporary file.

    Raises
    ------
    OSError
        Why it cannot be written, the path named in the message.
    """
    path = Path(path)
    if directory and path.exists() and not path.is_dir():
        raise NotADirectoryError(f"cannot write {path}: it exists and is not a folder")
    if not directory and path.is_dir():
        raise IsADirectoryError(f"cannot write {path}: it is a folder, not a file")
    folder = path if directory else path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        if not folder.is_dir():
            raise NotADirectoryError(f"{folder} is not a folder")
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise OSError(f"cannot write {path}: {getattr(error, 'strerror', None) or error}") from None
    return path
