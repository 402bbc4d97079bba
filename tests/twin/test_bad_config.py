"""Bad configuration or parameters: a node refuses to start with the loader's one-line error
(exit non-zero, no traceback); a run-time parameter out of range is refused with a reason."""
from __future__ import annotations

import os
import re
import subprocess

import pytest

from pneumo_twin.config import default_config_path

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(120)]


def _run(name, args, env):
    from ament_index_python.packages import get_package_prefix

    exe = os.path.join(get_package_prefix("pneumo_twin"), "lib", "pneumo_twin", name)
    return subprocess.run([exe, "--ros-args", *args], env=env, capture_output=True, text=True,
                          timeout=60, stdin=subprocess.DEVNULL)


def _one_line_error(result, name, *words):
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{name}: error: "), result.stderr
    assert "Traceback" not in result.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_nodes_refuse_a_bad_config_or_parameter(tmp_path, ros_env):
    bad = tmp_path / "bad.yaml"
    config = default_config_path()
    text = re.sub(r"distribution_pressure: *\S+", "distribution_pressure: -8.0e+5",
                  config.read_text(), count=1)
    records = config.resolve().parent.parent / "records"
    bad.write_text(text.replace("../records/", f"{records}/"))
    result = _run("actuator_node", ["-p", f"config:={bad}", "-p", "unit:=unit_a"], ros_env)
    _one_line_error(result, "actuator_node", str(bad), "distribution_pressure", "-800000")
    result = _run("distribution_node", ["-p", "grid_spacing:=5.0"], ros_env)
    _one_line_error(result, "distribution_node", "grid_spacing", "5.0")
    result = _run("compressor_node", ["-p", f"config:={tmp_path}/missing.yaml"], ros_env)
    _one_line_error(result, "compressor_node", "missing.yaml")
    result = _run("cycle_controller", ["-p", "machine:=nope"], ros_env)
    _one_line_error(result, "cycle_controller", "nope", "machine_1")


def test_run_time_parameter_out_of_range_is_refused(ros_executor):
    from rclpy.parameter import Parameter

    from pneumo_twin.nodes.actuator_node import ActuatorNode

    node = ActuatorNode("pt_test_actuator_parameters", context=ros_executor.context,
                        parameter_overrides=[Parameter("unit", value="unit_b")])
    try:
        result, = node.set_parameters([Parameter("lag_limit", value=5.0)])
        assert not result.successful and "lag_limit" in result.reason, result.reason
        result, = node.set_parameters([Parameter("rate", value=10.0)])
        assert not result.successful and "read-only" in result.reason.lower(), result.reason
        result, = node.set_parameters([Parameter("lag_limit", value=0.002)])
        assert result.successful and node.lag_limit == 0.002
        descriptor = node.describe_parameter("rate")
        assert descriptor.read_only and "[Hz]" in descriptor.description
        assert descriptor.floating_point_range[0].to_value == 1000.0
    finally:
        node.destroy_node()
