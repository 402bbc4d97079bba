"""Rewrite what is readable of a damaged or unfinished bag into a new, closed bag.

Offers: RecoveryReport, recover_bag.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from pneumo_twin.bag.reader import BagReader

__all__ = ["RecoveryReport", "recover_bag"]


@dataclass
class RecoveryReport:
    """What :func:`recover_bag` wrote.

    Attributes
    ----------
    output : pathlib.Path
        The repaired bag directory.
    counts : dict of str to int
        Messages recovered per topic.
    problems : list of Problem
        What was found damaged or missing in the source.
    """

    output: Path
    counts: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)

    @property
    def total(self):
        """Messages recovered."""
        return sum(self.counts.values())


def recover_bag(source, output, *, compression="zstd"):
    """Rewrite every readable message of ``source`` into a new, closed bag at ``output``.

    Parameters
    ----------
    source : str or os.PathLike
        A bag directory or ``.mcap`` file, possibly truncated (recorder killed) or damaged.
    output : str or os.PathLike
        The bag directory to create (must not exist, or be empty).
    compression : str, optional
        Chunk compression of the output.

    Returns
    -------
    RecoveryReport

    Raises
    ------
    BagError
        When ``source`` has no storage file.
    FileExistsError
        When ``output`` exists and is not empty.
    """
    from pneumo_twin.bag.writer import BagWriter

    reader = BagReader(source)
    writer = BagWriter(output, compression=compression)
    counts = Counter()
    current_file = None
    try:
        for message in reader.messages():
            if current_file is not None and message.file != current_file:
                writer.split()
            current_file = message.file
            try:
                topic_id = writer.topic_id(message.topic)
            except KeyError:
                info = reader.topics[message.topic]
                name, _, data = reader.schemas[message.topic]
                topic_id = writer.add_topic(
                    message.topic, name, definition=data.decode("utf-8"),
                    offered_qos_profiles=info.offered_qos_profiles or None,
                    type_hash=info.type_description_hash,
                    serialization_format=info.serialization_format)
            writer.write(topic_id, message.data, message.log_time, message.publish_time,
                         message.sequence)
            counts[message.topic] += 1
    finally:
        writer.close()
    return RecoveryReport(output=Path(output), counts=dict(counts), problems=reader.problems)
