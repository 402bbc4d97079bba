"""Every executable of pneumo_twin is installed where `ros2 run` looks and runs."""
from __future__ import annotations

import ast
import os
import re
import subprocess
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(120)]

PACKAGE_DIR = Path(__file__).resolve().parents[2] / "pneumo_twin"
HELP_TIMEOUT = 30.0


def _setup_py_list(name: str) -> list[tuple[str, str]]:
    """The literal list ``name = [...]`` of pneumo_twin/setup.py."""
    tree = ast.parse((PACKAGE_DIR / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise AssertionError(f"setup.py defines no {name} list")


DECLARED = sorted(name for name, _ in _setup_py_list("COMMANDS") + _setup_py_list("NODES"))


@pytest.fixture(scope="module")
def lib_dir(repo_root: Path) -> Path:
    from ament_index_python.packages import get_package_prefix

    prefix = Path(get_package_prefix("pneumo_twin"))
    assert prefix.resolve() == (repo_root / "ros_ws/install/pneumo_twin").resolve(), (
        f"pneumo_twin resolves to {prefix}, not this checkout's ros_ws/install"
    )
    return prefix / "lib" / "pneumo_twin"


def test_installed_executables_are_the_declared_ones(lib_dir: Path) -> None:
    installed = sorted(p.name for p in lib_dir.iterdir() if p.is_file() and os.access(p, os.X_OK))
    assert installed == DECLARED


@pytest.mark.parametrize("name", DECLARED)
def test_executable_runs_help(lib_dir: Path, name: str, ros_env: dict[str, str]) -> None:
    exe = lib_dir / name
    assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} is not an executable file"
    try:
        result = subprocess.run(
            [str(exe), "--help"], env=ros_env, capture_output=True, text=True,
            timeout=HELP_TIMEOUT, stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{name} --help did not finish within {HELP_TIMEOUT:.0f} s", pytrace=False)
    assert result.returncode == 0, f"{name} --help exited {result.returncode}:\n{result.stderr}"
    assert "usage" in result.stdout.lower(), result.stdout


def test_versions_agree() -> None:
    """package.xml (read by setup.py) and pneumo_twin.__version__ agree."""
    from pneumo_twin import __version__

    xml = re.search(r"<version>([^<]+)</version>", (PACKAGE_DIR / "package.xml").read_text())
    assert xml and xml.group(1) == __version__
