"""File helpers shared by the commands, studies and the warm-up.

Offers: ``atomic_write`` (write through a temporary file renamed over the target),
``atomic_write_text``, ``source_digest`` (SHA-256 of a set of source files).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_text", "source_digest"]


def atomic_write(path: str | os.PathLike, write: Callable[[str], object]) -> Path:
    """Create or replace ``path`` so that readers see the old file or the whole new one.

    Parameters
    ----------
    path : path
        The file to write; its directory is created if needed.
    write : callable
        ``write(temporary_path)`` writes the content to the temporary file (same directory,
        so the final rename is atomic); for instance ``lambda tmp: figure.savefig(tmp)``.

    Returns
    -------
    pathlib.Path
        ``path``.

    Notes
    -----
    The temporary file is removed when ``write`` raises, and the target is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".tmp")
    os.close(handle)
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """``atomic_write`` of a UTF-8 text."""
    return atomic_write(path, lambda temporary: Path(temporary).write_text(text,
                                                                          encoding="utf-8"))


def source_digest(root: str | os.PathLike, relative_paths: Iterable[str]) -> str:
    """SHA-256 hex digest of source files, each keyed by its path relative to ``root``.

    Parameters
    ----------
    root : path
        Directory the paths are relative to.
    relative_paths : iterable of str
        ``"physics/chamber.py"``-style paths, hashed in the order given (sort them first
        when the order is not meaningful).

    Returns
    -------
    str
        64 hex digits; it changes when a file's name or content changes.
    """
    root = Path(root)
    digest = hashlib.sha256()
    for name in relative_paths:
        digest.update(f"{name}\0".encode())
        digest.update((root / name).read_bytes())
    return digest.hexdigest()
