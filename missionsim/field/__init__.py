"""Signal sources: the pool light and (see ``pinger``) the aircraft's acoustic beacon."""

from missionsim.field.light import LightSpec, light_reading, objective

#: The scenario's ``source`` section; a discriminated union on ``kind`` once more
#: source kinds exist.
SourceSpec = LightSpec

__all__ = ["LightSpec", "SourceSpec", "light_reading", "objective"]
