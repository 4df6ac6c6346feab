"""Signal sources: the pool light and the aircraft's acoustic beacon (pinger)."""

from typing import Annotated

import numpy as np
from pydantic import Discriminator, Tag

from missionsim.field.light import LightSpec, light_reading, objective
from missionsim.field.pinger import PingerSpec, detection_range_m, pinger_reading


def _source_kind(value) -> str:
    """The ``kind`` tag of a source section; a section without one is the pool light."""
    if isinstance(value, dict):
        return value.get("kind", "light")
    return getattr(value, "kind", "light")


#: The scenario's ``source`` section, discriminated on ``kind`` (default ``light``).
SourceSpec = Annotated[Annotated[LightSpec, Tag("light")] | Annotated[PingerSpec, Tag("pinger")],
                       Discriminator(_source_kind)]


def reading(spec: LightSpec | PingerSpec, positions: np.ndarray,
            t: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free ``(reading, detected)`` at ``positions`` (..., D) sampled at times ``t``.

    The light is steady (``t`` unused); a reading is detected ("positive", III.E.3) when
    it exceeds the light's threshold. The pinger needs a ping in the sample's window and
    enough signal excess (``missionsim.field.pinger``).
    """
    if spec.kind == "light":
        g = light_reading(spec, np.asarray(positions, float))
        return g, g > spec.threshold
    if spec.kind == "pinger":
        return pinger_reading(spec, positions, t)
    raise ValueError(f"unknown source kind {spec.kind!r}")


__all__ = ["LightSpec", "PingerSpec", "SourceSpec", "detection_range_m", "light_reading",
           "objective", "pinger_reading", "reading"]
