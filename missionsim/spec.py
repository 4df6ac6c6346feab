"""The base of every scenario section: typed, frozen, unknown keys rejected.

Each subsystem owns the pydantic model of its own scenario section (for example
``missionsim.comms`` owns ``ChannelSpec``); ``missionsim.scenario`` composes them.
"""

from pydantic import BaseModel, ConfigDict


class Spec(BaseModel):
    """Base for scenario sections: ``extra="forbid"``, frozen, validated defaults."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)
