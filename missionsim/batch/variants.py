"""Randomised variants of the bundled mission scenarios, for a generalisation check.

A *variant* is a bundled scenario file (outside ``scenarios/thesis/``) with a set of
dotted-path overrides, exactly what ``missionsim run FILE --set PATH=VALUE ...`` applies,
so every variant is validated by the normal loader and reproduced by one command.
Variant ``i`` of root seed ``S`` is drawn from its own stream
(``numpy.random.default_rng([S, i, family])``, the family as a fixed integer key): it
depends on ``(S, i)`` and the family only, so a check can be
extended (more variants) or resumed without redrawing the others.

What is drawn (only documented scenario fields):

- the base file, uniformly among the family's (:data:`FAMILIES`);
- ``team.size``: 4-40, uniform;
- the drop zone, ``team.start: {kind: random, low_m, high_m}``: a square of side
  2-15 m (pool) or 200-1,500 m (ocean) with a depth band, inside the water box;
- the source position: in the pool the light anywhere 3 m or more inside the walls,
  2-7 m deep (the drop zone anywhere in the pool, so the light may be inside it); in the
  ocean the beacon on the seabed and the drop zone's centre 1-8 km from it in 3D
  (``OCEAN_RANGE_M``), the zone inside the 8 x 8 km box;
- the protocol, ``mission.comms.protocol: {kind: K}`` with that kind's defaults, K one
  of :data:`PROTOCOLS`;
- the loss per reception, ``mission.comms.channel.loss: {kind: constant, probability:
  p}``, p uniform in 0-0.2 (none on the ideal channel, which is lossless);
- the root ``seed`` (run 0 of it is simulated).

The rest of each file (its rules, cycle, lanes, limits, errors) is kept as bundled:
the check asks whether the files' rules generalise, not whether other settings would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: family -> bundled base files (under ``scenarios/``) that share one water box
FAMILIES: dict[str, tuple[str, ...]] = {
    "pool": ("protocols/latency_base.yaml", "protocols/pool_tdma.yaml",
             "protocols/pool_aloha.yaml", "protocols/pool_event_triggered.yaml",
             "protocols/pool_ideal.yaml", "drop/pool_drop_zone.yaml",
             "drop/pool_drop_zone_4.yaml", "drop/pool_drop_zone_40.yaml"),
    "ocean": ("ocean/pinger_search.yaml", "drop/ocean_drop_near.yaml",
              "drop/ocean_drop_far.yaml"),
}
PROTOCOLS = ("round_robin", "tdma", "aloha", "event_triggered", "ideal")
TEAM_SIZE = (4, 40)
LOSS = (0.0, 0.2)
#: ocean: 3D distance of the drop zone's centre from the beacon (m)
OCEAN_RANGE_M = (1000.0, 8000.0)
#: the water boxes of the bundled files (x, y, z low / high, m)
POOL_BOX = ((-25.0, -25.0, -8.0), (25.0, 25.0, 0.0))
OCEAN_BOX = ((-4000.0, -4000.0, -4000.0), (4000.0, 4000.0, 0.0))


@dataclass(frozen=True)
class Ranges:
    """The ranges drawn from (defaults: the documented check; wider ones find the edge)."""

    team_size: tuple[int, int] = TEAM_SIZE
    loss: tuple[float, float] = LOSS
    ocean_range_m: tuple[float, float] = OCEAN_RANGE_M
    protocols: tuple[str, ...] = PROTOCOLS


@dataclass(frozen=True)
class Variant:
    """Variant ``index`` of a check: a base file and its overrides."""

    index: int
    family: str
    base: str
    overrides: dict = field(hash=False)
    #: what was drawn, for the report (the overrides say the same as scenario values)
    drawn: dict = field(hash=False)


def draw(family: str, seed: int, index: int, ranges: Ranges = Ranges()) -> Variant:
    """Variant ``index`` of ``family`` under root seed ``seed``."""
    if family not in FAMILIES:
        raise ValueError(f"family {family!r}: one of {', '.join(FAMILIES)}")
    rng = np.random.default_rng([int(seed), int(index), _family_key(family)])
    base = FAMILIES[family][int(rng.integers(len(FAMILIES[family])))]
    size = int(rng.integers(ranges.team_size[0], ranges.team_size[1] + 1))
    geometry = _pool_geometry(rng) if family == "pool" else _ocean_geometry(rng, ranges)
    kind = ranges.protocols[int(rng.integers(len(ranges.protocols)))]
    loss = None if kind == "ideal" else round(float(rng.uniform(*ranges.loss)), 4)
    root = int(rng.integers(2**31 - 1))
    overrides = {"seed": root, "team.size": size,
                 "team.start": {"kind": "random", "low_m": geometry["low_m"],
                                "high_m": geometry["high_m"]},
                 "source.position_m": geometry["source_m"],
                 "mission.comms.protocol": {"kind": kind}}
    if loss is not None:
        overrides["mission.comms.channel.loss"] = {"kind": "constant", "probability": loss}
    drawn = {"team_size": size, "protocol": kind, "loss": 0.0 if loss is None else loss,
             "zone_side_m": geometry["side_m"], "range_m": geometry["range_m"]}
    return Variant(int(index), family, base, overrides, drawn)


def _family_key(family: str) -> int:
    return list(FAMILIES).index(family)


def _r(v: float, digits: int) -> float:
    return round(float(v), digits)


def _pool_geometry(rng: np.random.Generator) -> dict:
    """A drop zone anywhere in the pool (1 m inside the walls) and the light 3 m inside."""
    (lx, ly, _), (hx, hy, _) = POOL_BOX
    side = float(rng.uniform(2.0, 15.0))
    cx = rng.uniform(lx + 1 + side / 2, hx - 1 - side / 2)
    cy = rng.uniform(ly + 1 + side / 2, hy - 1 - side / 2)
    top = float(rng.uniform(-4.0, -1.0))
    bottom = float(rng.uniform(-7.5, top - 1.0))
    light = [_r(rng.uniform(lx + 3, hx - 3), 2), _r(rng.uniform(ly + 3, hy - 3), 2),
             _r(rng.uniform(-7.0, -2.0), 2)]
    low = [_r(cx - side / 2, 2), _r(cy - side / 2, 2), _r(bottom, 2)]
    high = [_r(cx + side / 2, 2), _r(cy + side / 2, 2), _r(top, 2)]
    centre = np.array([(low[i] + high[i]) / 2 for i in range(3)])
    return {"low_m": low, "high_m": high, "source_m": light, "side_m": _r(side, 2),
            "range_m": _r(np.linalg.norm(centre - light), 2)}


def _ocean_geometry(rng: np.random.Generator, ranges: Ranges) -> dict:
    """The beacon on the seabed, the drop zone's centre 1-8 km from it (3D), the zone
    inside the box with a 100 m margin. The range is drawn first and the rest (zone,
    depth band, beacon, bearing) drawn again until it fits at that range (a range is
    drawn anew only after 1,000 misses), so the ranges stay near uniform."""
    (lx, ly, lz), (hx, hy, _) = OCEAN_BOX
    margin = 100.0
    dist = float(rng.uniform(*ranges.ocean_range_m))
    for attempt in range(20_000):
        if attempt and attempt % 1000 == 0:
            dist = float(rng.uniform(*ranges.ocean_range_m))
        side = float(rng.uniform(200.0, 1500.0))
        top = float(rng.uniform(-3700.0, -3400.0))
        bottom = float(rng.uniform(-3900.0, top - 100.0))
        beacon = np.array([rng.uniform(lx + margin, hx - margin),
                           rng.uniform(ly + margin, hy - margin), lz])
        dz = (top + bottom) / 2 - lz
        if dist <= abs(dz):
            continue
        horiz = math.sqrt(dist**2 - dz**2)
        theta = float(rng.uniform(0, 2 * math.pi))
        cx, cy = beacon[0] + horiz * math.cos(theta), beacon[1] + horiz * math.sin(theta)
        half = side / 2
        if not (lx + margin + half <= cx <= hx - margin - half
                and ly + margin + half <= cy <= hy - margin - half):
            continue
        low = [_r(cx - half, 1), _r(cy - half, 1), _r(bottom, 1)]
        high = [_r(cx + half, 1), _r(cy + half, 1), _r(top, 1)]
        centre = np.array([(low[i] + high[i]) / 2 for i in range(3)])
        source = [_r(beacon[0], 1), _r(beacon[1], 1), lz]
        return {"low_m": low, "high_m": high, "source_m": source, "side_m": _r(side, 1),
                "range_m": _r(np.linalg.norm(centre - np.array(source)), 1)}
    raise ValueError(f"no ocean geometry fits the box at range {ranges.ocean_range_m} m")
