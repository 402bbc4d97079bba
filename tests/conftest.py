"""Shared fixtures of the pneumo-twin tests.

ROS isolation: each pytest session gets its own ``ROS_DOMAIN_ID`` (1..101,
from the pid; ``PNEUMO_TEST_ROS_DOMAIN_ID`` overrides it) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, set in ``os.environ`` so that
every subprocess a test starts inherits them.

The ``ros`` marker (automatic for everything under tests/ros/) skips a test
when the ROS workspace is not available (rclpy not installed, or
ros_ws/install not sourced: run ``. scripts/env``). With ``CI`` set, the
same condition FAILS the test instead. Only that condition skips: once
rclpy and the workspace are found, any error is a test failure.
"""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from collections.abc import Callable

import pytest
from fastdds_shm import clean_zombie_shm

REPO_ROOT = Path(__file__).resolve().parent.parent
ROS_TESTS_DIR = REPO_ROOT / "tests" / "ros"
WORKSPACE_PACKAGES = ("pneumo_msgs", "pneumo_twin")


def _session_domain_id() -> int:
    override = os.environ.get("PNEUMO_TEST_ROS_DOMAIN_ID")
    if override:
        return int(override)
    return 1 + os.getpid() % 101


def other_domain_id(domain_id: int) -> int:
    """A valid domain ID (1..101) different from ``domain_id``."""
    return (domain_id + 50) % 101 + 1


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def ros_unavailable_reason() -> str | None:
    """Why the ROS workspace cannot be used here, or None when it can."""
    if importlib.util.find_spec("rclpy") is None:
        return "rclpy is not installed (run scripts/setup, then . scripts/env)"
    if importlib.util.find_spec("ament_index_python") is None:
        return "ament_index_python is not installed (run scripts/setup)"
    if not os.environ.get("AMENT_PREFIX_PATH"):
        return "AMENT_PREFIX_PATH is not set (source the environment: . scripts/env)"
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    for pkg in WORKSPACE_PACKAGES:
        try:
            get_package_prefix(pkg)
        except PackageNotFoundError:
            return f"ROS package {pkg} not found on AMENT_PREFIX_PATH (. scripts/env)"
    return None


def pytest_configure(config: pytest.Config) -> None:
    # numba checks a cached kernel against its own file only: drop the cache of physics/ and
    # models/ when any of their sources changed, so plain pytest never runs stale kernels.
    from pneumo_twin.warmup import clear_stale_kernel_cache

    clear_stale_kernel_cache()
    os.environ["ROS_DOMAIN_ID"] = str(_session_domain_id())
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)
    os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy, warns
    # rosidl_parser's lark-parser 0.12 imports sre_parse (deprecated in 3.11).
    config.addinivalue_line("filterwarnings", "ignore:module 'sre_:DeprecationWarning")
    if not any(m.split(":")[0].strip() == "ros" for m in config.getini("markers")):
        config.addinivalue_line(
            "markers", "ros: needs the built ROS 2 workspace (skipped without it, failed in CI)"
        )


def pytest_report_header(config: pytest.Config) -> str:
    return (
        f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if ROS_TESTS_DIR in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.ros)


_ros_reason_cache: list[str | None] = []


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("ros") is None:
        return
    if not _ros_reason_cache:
        _ros_reason_cache.append(ros_unavailable_reason())
    reason = _ros_reason_cache[0]
    if reason is None:
        return
    if in_ci():
        pytest.fail(f"ROS workspace required in CI: {reason}", pytrace=False)
    pytest.skip(reason)


def pytest_sessionstart(session: pytest.Session) -> None:
    clean_zombie_shm()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    clean_zombie_shm()


def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None) -> None:
    if item.get_closest_marker("ros") is not None:
        clean_zombie_shm()


# --- fixtures ----------------------------------------------------------------


@pytest.fixture(scope="session")
def plant():
    """The embedded default plant (``pneumo_twin/config/plant.yaml``: one machine, units a, b,
    c of load cases A, B, C)."""
    from pneumo_twin.config import default_config_path, load_plant

    return load_plant(default_config_path())


@pytest.fixture(scope="session")
def units(plant):
    """The default plant's first machine's units, resolved (throttle beta set to its target),
    as ``MachineCoSimulation(units=...)`` takes them."""
    from pneumo_twin.models.throttle_target import resolve_machine_units

    return tuple(resolve_machine_units(plant.machines[0], plant.ambient))


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return int(os.environ["ROS_DOMAIN_ID"])


@pytest.fixture(scope="session")
def other_ros_domain_id(ros_domain_id: int) -> int:
    """A domain ID (1..101) that is not this session's."""
    return other_domain_id(ros_domain_id)


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for a ROS subprocess of this session (a copy to modify)."""
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def ros_executor():
    """A SingleThreadedExecutor in its own rclpy context, on the session's domain."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    executor = SingleThreadedExecutor(context=context)
    try:
        yield executor
    finally:
        executor.shutdown()
        context.try_shutdown()


@pytest.fixture
def ros_node(request: pytest.FixtureRequest, ros_executor):
    """An rclpy node of the test, spun by ``ros_spin``."""
    import rclpy

    name = "pt_test_" + "".join(c if c.isalnum() else "_" for c in request.node.name)[:60]
    node = rclpy.create_node(name, context=ros_executor.context)
    ros_executor.add_node(node)
    try:
        yield node
    finally:
        ros_executor.remove_node(node)
        node.destroy_node()


@pytest.fixture
def ros_spin(ros_executor) -> Callable[[], None]:
    """``ros_spin()``: process the callbacks that are ready (waits up to 50 ms)."""
    return lambda: ros_executor.spin_once(timeout_sec=0.05)
