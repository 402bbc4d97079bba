"""Many extended-model runs: the disk cache, its code version and the process pool.

Offers
------
DEFAULT_CACHE_DIR
    ``out/cache/extended`` (relative to the working directory).
extended_code_version
    The code version the cache entries are keyed with: the package version and
    :func:`pneumo_twin.files.source_digest` (the one digest of the project's caches) of every
    model and physics source and of the simulation module
    :mod:`pneumo_twin.studies.extended_run`.
run_extended
    Run extended specs (each distinct one once) through the cache, over the runner's warm
    process pool, with ``progress(done, total, result)``.
raise_failures
    One SimulationError naming every failed run.

Re-exported by :mod:`pneumo_twin.studies.extended`.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import json
import os
import time
from pathlib import Path

from pneumo_twin import __version__
from pneumo_twin.errors import DomainError, SimulationError
from pneumo_twin.files import source_digest
from pneumo_twin.studies.extended_run import simulate_extended
from pneumo_twin.studies.runner import process_pool, read_cache_entry, write_cache_entry

__all__ = ["DEFAULT_CACHE_DIR", "extended_code_version", "run_extended", "raise_failures"]

DEFAULT_CACHE_DIR = Path("out") / "cache" / "extended"
"""Default cache folder of the extended runs, relative to the working directory."""
_CODE_FOLDERS = ("models", "physics")
_SIMULATION_MODULES = ("studies/extended_run.py",)
_code_version = None


def extended_code_version():
    """``'<package version>+<12 hex digits>'``: the source digest of every model and physics
    module and of the simulation module (a change in machine.py, the supply network or
    extended_run.py reruns everything; a change in the figures, tables or studies does not)."""
    global _code_version
    if _code_version is None:
        root = Path(__file__).resolve().parents[1]
        names = sorted(path.relative_to(root).as_posix() for folder in _CODE_FOLDERS
                       for path in (root / folder).rglob("*.py"))
        digest = source_digest(root, [*names, *_SIMULATION_MODULES])
        _code_version = f"{__version__}+{digest[:12]}"
    return _code_version


def _key(spec):
    text = json.dumps({"spec": spec.canonical(), "code": extended_code_version()},
                      sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _worker(spec, key, cache_path):
    try:
        result = simulate_extended(spec)
    except (SimulationError, DomainError) as error:
        return {"label": spec.label, "error": f"{type(error).__name__}: {error}"}
    result = json.loads(json.dumps(result))     # cached and fresh results alike
    if cache_path is not None:
        write_cache_entry(Path(cache_path), key, spec,
                          json.dumps(result, separators=(",", ":"), default=str),
                          extended_code_version())
    return result


def _cost(spec):
    if spec.machine.supply_model != "extended":
        return 0.0
    return spec.max_cycles / spec.grid_spacing ** 2   # finer grids first


def run_extended(specs, *, cache_dir=DEFAULT_CACHE_DIR, use_cache=True, workers=None,
                 progress=None):
    """Run extended specs (each distinct one once), through the cache, over a process pool.

    Parameters
    ----------
    specs : sequence of ExtendedSpec
    cache_dir : str or os.PathLike or None
        Folder of ``<key>.json`` results; None: no cache.
    use_cache : bool
        False reruns every spec (and refreshes the cache).
    workers : int, optional
        Processes; default ``os.cpu_count()``; 1 runs in this process.
    progress : callable, optional
        ``progress(done, total, result)`` after each finished run (``result`` None for the
        first call, before any run).

    Returns
    -------
    results : list of dict
        One per spec, in order: :func:`simulate_extended` records (``"cached": True`` when
        read from the cache), or ``{"label", "error"}``.
    stats : dict
        ``requested``, ``distinct``, ``cached``, ``simulated``, ``failed``, ``workers``,
        ``wall_time`` [s].
    """
    started = time.perf_counter()
    specs = list(specs)
    keys = [_key(spec) for spec in specs]
    distinct = dict(zip(keys, specs))
    cache = None if cache_dir is None else Path(cache_dir)
    done, todo = {}, []
    for key in distinct:
        cached = (read_cache_entry(cache / f"{key}.json", extended_code_version())
                  if (cache and use_cache) else None)
        if cached is not None:
            done[key] = dict(cached, cached=True)
        else:
            todo.append(key)
    todo.sort(key=lambda key: -_cost(distinct[key]))
    workers = max(1, min(int(workers or os.cpu_count() or 1), max(1, len(todo))))
    if progress:
        progress(0, len(todo), None)

    def arguments(key):
        return distinct[key], key, None if cache is None else str(cache / f"{key}.json")

    def finish(key, result, count):
        done[key] = dict(result, cached=False)
        if progress:
            progress(count, len(todo), done[key])

    if workers == 1:
        for count, key in enumerate(todo, start=1):
            finish(key, _worker(*arguments(key)), count)
    elif todo:
        pool = process_pool(workers)        # the runner's warm pool
        try:
            futures = {pool.submit(_worker, *arguments(key)): key for key in todo}
            for count, future in enumerate(concurrent.futures.as_completed(futures), start=1):
                finish(futures[future], future.result(), count)
        finally:
            pool.shutdown(cancel_futures=True)
    failed = sum(1 for key in todo if "error" in done[key])
    stats = {"requested": len(specs), "distinct": len(distinct),
             "cached": len(distinct) - len(todo), "simulated": len(todo), "failed": failed,
             "workers": workers if todo else 0, "wall_time": time.perf_counter() - started}
    return [done[key] for key in keys], stats



def raise_failures(results):
    """Raise one SimulationError naming every result that holds an ``"error"``."""
    failed = [f"{r['label']}: {r['error']}" for r in results if "error" in r]
    if failed:
        raise SimulationError("; ".join(dict.fromkeys(failed)))
