"""Fast DDS shared memory left by killed test processes (used by tests/conftest.py).

Offers: clean_zombie_shm.
"""
from __future__ import annotations

import contextlib
import importlib.util
import io
import sys
from pathlib import Path


def _fastdds_shm_cleaner():
    """Fast DDS's own ``fastdds shm clean`` (tools/fastdds/shm/clean.py in the venv), or None."""
    path = Path(sys.prefix) / "tools" / "fastdds" / "shm" / "clean.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location("_fastdds_shm_clean", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception:       # another Fast DDS layout: no cleaning, nothing else changes
        return None
    return module.Clean


_shm_cleaner: list = []


def clean_zombie_shm() -> None:
    """Remove the Fast DDS shared-memory ports and segments whose owner process is gone.

    Tests SIGKILL node processes on purpose; each leaves its segments and ports in /dev/shm
    (RAM), where they add up over a session and between sessions. Only files whose owner's
    lock is free are removed (the tool's rule), so running processes keep theirs.
    """
    if not _shm_cleaner:
        _shm_cleaner.append(_fastdds_shm_cleaner())
    if _shm_cleaner[0] is None:
        return
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            _shm_cleaner[0]().run()
        except OSError:
            pass
