"""The dashboard's JavaScript CDR reader (hmi/static/cdr.js) against rclpy's serialisation.

Every message type the bridge serves (each ``pneumo_msgs`` type and diagnostic_msgs'
DiagnosticArray), filled with non-default values (``tests/ros/msgfill.py``: nested messages,
sequences, strings, NaN), serialised by rclpy (the bytes DDS carries), decoded by ``cdr.js`` in
Node.js from the ``ros2msg`` schema text the bridge advertises: every leaf equal.
"""
from __future__ import annotations

import base64
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROS_TESTS = Path(__file__).resolve().parents[1] / "ros"
if str(ROS_TESTS) not in sys.path:
    sys.path.insert(0, str(ROS_TESTS))

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]

RUNNER = r"""
const cdr = require(process.argv[2]);
const cases = JSON.parse(require("fs").readFileSync(0, "utf8"));
const out = cases.map(function (c) {
  const decoder = new cdr.Decoder(c.type, c.schema);
  return decoder.decode(Uint8Array.from(Buffer.from(c.data, "base64")));
});
process.stdout.write(JSON.stringify(out, function (key, value) {
  return (typeof value === "number" && !isFinite(value)) ? "nonfinite:" + value : value;
}));
"""


def json_leaves(value, path=""):
    if isinstance(value, dict):
        for key, item in value.items():
            yield from json_leaves(item, f"{path}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from json_leaves(item, f"{path}[{i}]")
    else:
        if isinstance(value, str) and value.startswith("nonfinite:"):
            value = float(value.split(":", 1)[1])
        yield path, value


def plain(value):
    if isinstance(value, bytes) and len(value) == 1:
        return value[0]
    return value


def same(a, b):
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    if isinstance(a, bool) or isinstance(b, bool):
        return bool(a) == bool(b)
    return a == b


def test_cdr_js_decodes_every_served_type_as_rclpy_serialises_it(tmp_path, repo_root):
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        pytest.skip("Node.js is not installed (Debian package nodejs): cdr.js cannot run")
    from msgfill import fill, interface_types, leaves, message_class
    from rclpy.serialization import serialize_message

    from pneumo_twin.bag.msgdef import full_definition
    from pneumo_twin.hmi.dashboard import STATIC_DIR

    types = interface_types("pneumo_msgs") + ["diagnostic_msgs/msg/DiagnosticArray"]
    messages = [fill(message_class(t)) for t in types]
    cases = [{"type": t, "schema": full_definition(t),
              "data": base64.b64encode(serialize_message(m)).decode()}
             for t, m in zip(types, messages)]
    script = tmp_path / "run.js"
    script.write_text(RUNNER)
    result = subprocess.run([node, str(script), str(STATIC_DIR / "cdr.js")],
                            input=json.dumps(cases), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    decoded = json.loads(result.stdout)
    assert len(decoded) == len(types) >= 10
    for type_name, msg, js in zip(types, messages, decoded):
        expected = {path: plain(value) for path, value in leaves(msg)}
        got = dict(json_leaves(js))
        assert set(got) == set(expected), (type_name, set(got) ^ set(expected))
        differ = [p for p in expected if not same(expected[p], got[p])]
        assert not differ, (type_name, [(p, expected[p], got[p]) for p in differ[:5]])
