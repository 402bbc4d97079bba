"""The pipe-line package: its public names stay importable from the package, and the kernel
warm-up notices an edit in any of its modules (numba checks a cached function against its own
file only)."""

import importlib

from pneumo_twin.physics import pipe_line
from pneumo_twin.warmup import clear_stale_kernel_cache


def test_every_public_name_is_re_exported_from_the_module_that_defines_it():
    for name in pipe_line.__all__:
        value = getattr(pipe_line, name)
        owners = [module for module in ("correlations", "network")
                  if name in importlib.import_module(f"pneumo_twin.physics.pipe_line.{module}")
                  .__all__]
        assert len(owners) == 1, name
        owner = importlib.import_module(f"pneumo_twin.physics.pipe_line.{owners[0]}")
        assert getattr(owner, name) is value


def test_an_edit_in_a_kernel_subpackage_clears_the_subpackage_cache(tmp_path):
    cache = tmp_path / "physics" / "pipe_line" / "__pycache__"
    cache.mkdir(parents=True)
    (tmp_path / "models").mkdir()
    source = tmp_path / "physics" / "pipe_line" / "_boundary.py"
    source.write_text("x = 1\n")
    (cache / "_boundary._end_flux-1.py311.nbi").write_bytes(b"i")
    (cache / "_boundary._end_flux-1.py311.1.nbc").write_bytes(b"c")
    assert clear_stale_kernel_cache(tmp_path) == 2       # no stamp yet
    (cache / "_maccormack._network_step-1.py311.nbi").write_bytes(b"i")
    assert clear_stale_kernel_cache(tmp_path) == 0       # same sources: kept
    source.write_text("x = 2\n")                         # an edit one level down
    assert clear_stale_kernel_cache(tmp_path) == 1
    assert not list(cache.glob("*.nb?"))
