"""What a client is told about a topic: the foxglove_bridge channel shape.

A channel is advertised with ``encoding: cdr``, ``schemaName`` the ROS type (``pkg/msg/Type``)
and ``schemaEncoding: ros2msg`` with the full definition text (the type and every type it
uses), the same text the recorder writes into a bag
(:func:`pneumo_twin.bag.msgdef.full_definition`), so a client decodes the live feed and a
recorded bag alike.

Offers: ChannelSpec, channel_spec, MESSAGE_ENCODING, SCHEMA_ENCODING.
"""

from __future__ import annotations

from dataclasses import dataclass

from pneumo_twin.bag.msgdef import full_definition, normalize_type

__all__ = ["ChannelSpec", "channel_spec", "MESSAGE_ENCODING", "SCHEMA_ENCODING"]

MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"


@dataclass(frozen=True)
class ChannelSpec:
    """One advertised topic.

    Parameters
    ----------
    topic : str
        ROS topic name.
    type_name : str
        ``pkg/msg/Type``.
    schema : str
        ``ros2msg`` definition text.
    latched : bool
        The publishers offer transient-local durability: a new subscriber first gets the
        recent messages the bridge holds (as a late-joining DDS subscriber would).
    """

    topic: str
    type_name: str
    schema: str
    latched: bool = False

    def advertisement(self):
        """The channel fields of the protocol's ``advertise`` message (without ``id``)."""
        return {"topic": self.topic, "encoding": MESSAGE_ENCODING,
                "schemaName": self.type_name, "schema": self.schema,
                "schemaEncoding": SCHEMA_ENCODING}


def channel_spec(topic, type_name, latched=False):
    """The ``ChannelSpec`` of an installed ROS type.

    Raises
    ------
    pneumo_twin.bag.msgdef.MessageDefinitionError
        When the type's ``.msg`` definition (or a dependency's) is not installed.
    """
    name = normalize_type(type_name)
    return ChannelSpec(topic, name, full_definition(name), bool(latched))
