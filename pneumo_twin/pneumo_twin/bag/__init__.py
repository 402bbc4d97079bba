"""The bag layer: record, check, recover and replay rosbag2-style MCAP bags.

Offers
------
BagWriter, write_bag
    Write a bag directory (``<bag>/<bag>_0.mcap`` + ``metadata.yaml``) from CDR bytes
    (:mod:`pneumo_twin.bag.writer`).
BagReader, BagMessage, BagSummary, Problem
    Read a bag with every chunk CRC checked, report damage and what it lost
    (:mod:`pneumo_twin.bag.reader`, on the ``mcap`` parsers through
    :mod:`pneumo_twin.bag._mcap_scan`).
recover_bag, RecoveryReport
    Rewrite what is readable into a new, closed bag (:mod:`pneumo_twin.bag.recover`).
BagMetadata, TopicInfo, FileInfo, qos_dict
    rosbag2 format-9 ``metadata.yaml`` (:mod:`pneumo_twin.bag.metadata`).
full_definition
    ``ros2msg`` schema text of an installed type (:mod:`pneumo_twin.bag.msgdef`).
cycle_report
    Per-cycle air mass of every actuation unit from a bag (:mod:`pneumo_twin.bag.report`,
    imported on its own: it pulls in the models).

All times are integers in nanoseconds since the UNIX epoch: ``log_time`` the receive time,
``publish_time`` the header stamp when the type has a header, else the receive time.
Nothing here imports rclpy.
"""

from pneumo_twin.bag.metadata import BagMetadata, FileInfo, TopicInfo, qos_dict
from pneumo_twin.bag.msgdef import full_definition
from pneumo_twin.bag.reader import BagError, BagMessage, BagReader, BagSummary, Problem
from pneumo_twin.bag.recover import RecoveryReport, recover_bag
from pneumo_twin.bag.writer import BagWriter, write_bag

__all__ = ["BagWriter", "write_bag", "BagReader", "BagMessage", "BagSummary", "BagError",
           "Problem", "recover_bag", "RecoveryReport", "BagMetadata", "TopicInfo", "FileInfo",
           "qos_dict", "full_definition"]
