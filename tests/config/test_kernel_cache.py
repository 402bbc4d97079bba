"""The warm-up clears numba's cache when a kernel's dependencies changed (numba itself checks a
cached function against its own source file only)."""

from pneumo_twin.warmup import clear_stale_kernel_cache


def _package(tmp_path):
    for package, module in (("physics", "valve_flow.py"), ("models", "unit_kernel.py")):
        (tmp_path / package / "__pycache__").mkdir(parents=True)
        (tmp_path / package / module).write_text("x = 1\n")
        (tmp_path / package / "__pycache__" / f"{module[:-3]}.f-1.py311.nbi").write_bytes(b"i")
        (tmp_path / package / "__pycache__" / f"{module[:-3]}.f-1.py311.1.nbc").write_bytes(b"c")
        (tmp_path / package / "__pycache__" / f"{module[:-3]}.cpython-311.pyc").write_bytes(b"p")
    return tmp_path


def _cache_files(root):
    return sorted(p.name for p in root.glob("*/__pycache__/*.nb?"))


def test_cache_is_kept_while_the_sources_stay_and_cleared_when_one_changes(tmp_path):
    root = _package(tmp_path)
    assert clear_stale_kernel_cache(root) == 4          # no stamp yet: built from unknown sources
    assert _cache_files(root) == []
    assert list(root.glob("*/__pycache__/*.pyc"))        # Python's own cache is left alone
    (root / "models" / "__pycache__" / "unit_kernel.f-1.py311.nbi").write_bytes(b"i")
    assert clear_stale_kernel_cache(root) == 0           # same sources: the cache stays
    assert _cache_files(root) == ["unit_kernel.f-1.py311.nbi"]
    (root / "physics" / "valve_flow.py").write_text("x = 2\n")   # a dependency, not the kernel
    assert clear_stale_kernel_cache(root) == 1
    assert _cache_files(root) == []
