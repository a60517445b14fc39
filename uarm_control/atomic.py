"""Write files all-or-nothing: a temporary file in the same directory, then an atomic rename.

A reader (or a process that crashed half-way) never sees a partly written file under the final
name: it sees either the previous content or the new one.
"""
from __future__ import annotations

import os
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
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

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
