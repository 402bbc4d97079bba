"""ament_python package of the pneumo-twin digital twin.

Node executables are installed to ``lib/pneumo_twin/<name>`` (see setup.cfg),
where ``ros2 run`` and ``ament_index_python.get_package_prefix`` find them.
"""

import re
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "pneumo_twin"
# package.xml holds the version; pneumo_twin.__version__ must agree (tested).
VERSION = re.search(
    r"<version>([^<]+)</version>", (Path(__file__).parent / "package.xml").read_text()
).group(1)

# ROS node executables: (executable name, "module:function").
# Adding a node is one line here; tests/ros checks each runs `--help`.
NODES = [
    ("actuator_node", "pneumo_twin.nodes.actuator_node:main"),
    ("distribution_node", "pneumo_twin.nodes.distribution_node:main"),
    ("compressor_node", "pneumo_twin.nodes.compressor_node:main"),
    ("cycle_controller", "pneumo_twin.nodes.cycle_controller:main"),
    ("machine_node", "pneumo_twin.nodes.machine_node:main"),
    ("recorder", "pneumo_twin.nodes.recorder:main"),
    ("hmi_bridge", "pneumo_twin.nodes.hmi_bridge:main"),
]

# Plain command-line tools (also installed to lib/pneumo_twin/).
COMMANDS = [
    ("pneumo-twin", "pneumo_twin.cli:main"),
]

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(exclude=["test", "tests"]),
    # the dashboard page of the hmi_bridge (served from the installed package)
    package_data={"pneumo_twin.hmi": ["static/*.html", "static/*.js", "static/*.css"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # config -> ../config: the embedded default plant, found by
        # pneumo_twin.config.default_config_path() in an install without the repo.
        (f"share/{PACKAGE}/config", sorted(str(p) for p in Path("config").glob("*.yaml"))),
        (f"share/{PACKAGE}/records", sorted(str(p) for p in Path("records").glob("*.csv"))),
        (f"share/{PACKAGE}/config/foxglove",
         sorted(str(p) for p in Path("config/foxglove").glob("*.json"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="pneumo-twin developers",
    maintainer_email="dev@pneumo-twin.invalid",
    description="Digital twin of pneumatic actuators over ROS 2 Jazzy.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in COMMANDS + NODES],
    },
)
