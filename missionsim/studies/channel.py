"""The channel study: throughput, delivery and delay against offered load, apart from the
search.

N nodes and one sink (node N, at the origin, which never transmits). Each node is a Poisson
packet source: packets of ``readings_per_packet`` readings (one largest packet each) arrive
at rate ``lambda``; a node queues them and the chosen MAC protocol sends them, one packet
per broadcast, over the channel under the chosen reception rule. Every point reports:

- ``G``: the offered load asked for; ``G_tx``: the measured attempt rate (broadcasts x T /
  duration);
- ``S``: the throughput at the sink (packets decoded x T / duration);
- ``delivery``: packets decoded at the sink / packets generated;
- ``delay_mean_s``, ``delay_p95_s``: creation to last bit at the sink, decoded packets.

T is the unit of load: the packet's airtime for unslotted protocols, the slot for
``slotted_aloha`` (so that ``S = G e^-2G`` and ``S = G e^-G`` are the references:
Abramson 1970; Roberts 1975). ``lambda = G / (N T)``.

Geometry (``ring``): the N nodes evenly on a circle of ``radius_m`` around the sink, 10 m
deep like it, so every packet reaches the sink with the same delay and level: the textbook
case. ``disc``: the nodes uniformly distributed over the annulus between ``inner_m`` and
``radius_m`` around the sink, drawn from the run's geometry stream: levels differ, and under
``sinr`` a near node's packet captures the sink over a far one's. The study's capture
series use 2.7-4 km: the sink's delays then differ by at most 0.87 s, less than the 0.88 s
airtime, so packets of one slot still overlap there and the lift over the curves is
capture, not the packets of one slot arriving apart.

Pure ALOHA is the ``aloha`` protocol transmitting after an exponential delay of mean 1 ms
(``offered_load: null``): in effect on arrival. Slotted ALOHA is ``slotted_aloha`` with
``offered_load: null`` (every pending node transmits in the next slot).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import simpy

from missionsim.comms.channel import Channel, make_packet
from missionsim.comms.registry import make_protocol
from missionsim.comms.spec import CommsSpec

SINK_DEPTH_M = 10.0


class _NullRecorder:
    """The study counts at the sink; it keeps no event table."""

    def emit(self, *args, **kwargs) -> None:
        return None


class _Source:
    """A static node with a FIFO of packets (implements ``comms.Node``)."""

    def __init__(self, node_id: int, position, spec):
        self.id = int(node_id)
        self._pos = np.asarray(position, dtype=float)
        self.spec = spec
        self.queue: deque = deque()
        self.generated = 0
        self.decoded: list[tuple[int, float, float]] = []   # (sender, t_created, t_end)
        self._seq = 0

    @property
    def alive(self) -> bool:
        return True

    def position(self, t: float) -> np.ndarray:
        return self._pos

    def pending(self) -> int:
        return len(self.queue)

    def take_packet(self, t: float):
        if not self.queue:
            return None
        t_created = self.queue.popleft()
        self._seq += 1
        k = self.spec.readings_per_packet
        return make_packet(self.spec, sender=self.id, seq=self._seq,
                           readings=np.zeros((k, 4)), reading_times=np.full(k, t_created),
                           t_created=t_created)

    def deliver(self, packet, t: float) -> None:
        self.decoded.append((packet.sender, packet.t_created, t))


def positions(geometry: str, n: int, radius_m: float, rng: np.random.Generator,
              inner_m: float = 50.0) -> np.ndarray:
    """(n, 3) node positions around the sink at the origin (``ring`` or ``disc``)."""
    if geometry == "ring":
        a = 2 * np.pi * np.arange(n) / n
        r = np.full(n, float(radius_m))
    elif geometry == "disc":
        a = rng.uniform(0, 2 * np.pi, n)
        r = np.sqrt(rng.uniform((inner_m / radius_m) ** 2, 1.0, n)) * radius_m
    else:
        raise ValueError(f"unknown geometry {geometry!r}; known: ring, disc")
    return np.c_[r * np.cos(a), r * np.sin(a), np.full(n, -SINK_DEPTH_M)]


def load_unit_s(comms: CommsSpec) -> float:
    """T: the slot for slotted ALOHA, else the largest packet's airtime (s)."""
    if comms.protocol.kind == "slotted_aloha":
        return float(comms.protocol.slot_s)
    return float(comms.channel.max_airtime_s)


@dataclass(frozen=True)
class Point:
    """One simulated point of the study."""

    comms: CommsSpec
    n_nodes: int
    offered_load: float
    geometry: str
    radius_m: float
    packets: int = 1500
    seed: int = 0
    inner_m: float = 50.0


def simulate_point(point: Point) -> dict:
    """Run one point; returns its row (see the module docstring)."""
    comms, n, g = point.comms, int(point.n_nodes), float(point.offered_load)
    if n < 1 or g <= 0 or point.packets < 1:
        raise ValueError("channel study: n_nodes >= 1, offered_load > 0, packets >= 1")
    unit = load_unit_s(comms)
    rate = g / (n * unit)                       # packets per second per node
    duration = point.packets / (n * rate)
    env = simpy.Environment()
    where = positions(point.geometry, n, point.radius_m,
                      np.random.default_rng([point.seed, 1]), point.inner_m)
    nodes = [_Source(i, where[i], comms.channel) for i in range(n)]
    sink = _Source(n, (0.0, 0.0, -SINK_DEPTH_M), comms.channel)
    rec = _NullRecorder()
    channel = Channel(env, comms.channel, nodes + [sink], np.random.default_rng([point.seed, 2]),
                      rec)
    protocol = make_protocol(comms.protocol, env=env, nodes=nodes, channel=channel,
                             rng=np.random.default_rng([point.seed, 3]), recorder=rec,
                             cycle_s=unit)
    protocol.start()
    arrivals = np.random.default_rng([point.seed, 4])
    for node in nodes:
        env.process(_poisson(env, node, protocol, rate, duration, arrivals.spawn(1)[0]))
    env.run(until=duration)
    generated = sum(node.generated for node in nodes)
    done = [d for d in sink.decoded if d[2] <= duration]
    delays = np.array([t1 - t0 for _, t0, t1 in done])
    return {
        "protocol": comms.protocol.kind, "reception": comms.channel.reception,
        "geometry": point.geometry, "radius_m": float(point.radius_m),
        "inner_m": float(point.inner_m) if point.geometry == "disc" else math.nan, "n_nodes": n,
        "G": g, "G_tx": channel.stats["broadcasts"] * unit / duration,
        "S": len(done) * unit / duration, "delivery": len(done) / max(generated, 1),
        "delay_mean_s": float(delays.mean()) if len(delays) else math.nan,
        "delay_p95_s": float(np.percentile(delays, 95)) if len(delays) else math.nan,
        "generated": generated, "decoded": len(done), "duration_s": duration,
        "unit_s": unit, "seed": int(point.seed),
    }


def _poisson(env, node, protocol, rate, duration, rng):
    while True:
        gap = float(rng.exponential(1.0 / rate))
        if env.now + gap > duration:
            return
        yield env.timeout(gap)
        node.queue.append(env.now)
        node.generated += 1
        protocol.notify_new_data(node.id, env.now)


def pure_aloha_s(g):
    """Abramson's pure ALOHA throughput S = G e^-2G."""
    g = np.asarray(g, dtype=float)
    return g * np.exp(-2 * g)


def slotted_aloha_s(g):
    """Roberts' slotted ALOHA throughput S = G e^-G (packets per slot)."""
    g = np.asarray(g, dtype=float)
    return g * np.exp(-g)


#: series name -> (protocol section, reception, geometry, radius (m), max_range_m, label)
_PURE = {"kind": "aloha", "mean_delay_s": 1e-3, "offered_load": None}
SERIES = {
    "pure_collision_ring": (_PURE, "collision", "ring", 1000.0, 2000.0),
    "pure_sinr_ring": (_PURE, "sinr", "ring", 4000.0, 4000.0),
    "pure_sinr_disc": (_PURE, "sinr", "disc", 4000.0, 4000.0),
    "slotted_collision_ring": ({"kind": "slotted_aloha", "slot_s": 2.8, "offered_load": None},
                               "collision", "ring", 1000.0, 2000.0),
    "slotted_sinr_ring": ({"kind": "slotted_aloha", "slot_s": 4.1, "offered_load": None},
                          "sinr", "ring", 4000.0, 4000.0),
    "slotted_sinr_disc": ({"kind": "slotted_aloha", "slot_s": 4.1, "offered_load": None},
                          "sinr", "disc", 4000.0, 4000.0),
}
#: inner radius (m) of the capture series' annulus (see the module docstring)
CAPTURE_INNER_M = 2700.0
GRIDS = {
    "quick": ((0.25, 1.0, 3.0), 300),
    "default": ((0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0), 800),
}


def series_comms(name: str, modem_rate: int = 5) -> CommsSpec:
    """The comms section of study series ``name`` (Micro-Modem ``modem_rate``; straight
    path with spherical spreading and Thorp absorption at 25 kHz, Wenz noise)."""
    proto, reception, _, _, max_range = SERIES[name]
    return CommsSpec(channel={"modem_rate": modem_rate, "reception": reception,
                              "max_range_m": max_range,
                              "acoustics": {"propagation": "straight", "absorption": "thorp"}},
                     protocol=proto)


def study_points(grid: str = "default", n_nodes: int = 50, seed: int = 0,
                 series: tuple[str, ...] | None = None) -> list[tuple[str, Point]]:
    """Every (series name, point) of ``grid``."""
    loads, packets = GRIDS[grid]
    out = []
    for name in series or tuple(SERIES):
        _, _, geometry, radius, _ = SERIES[name]
        comms = series_comms(name)
        out += [(name, Point(comms, n_nodes, g, geometry, radius, packets, seed + k,
                             CAPTURE_INNER_M))
                for k, g in enumerate(loads)]
    return out


def _run_one(item):
    name, point = item
    return {"series": name, **simulate_point(point)}


def run_study(out, grid: str = "default", *, jobs: int = 1, n_nodes: int = 50, seed: int = 0,
              progress: bool = False, formats: tuple[str, ...] = ("csv",)):
    """Run every point into ``out/channel_study.csv`` (and/or ``.parquet``: ``formats``) and
    draw ``out/throughput.png`` and ``out/delivery_delay.png``; returns (table, paths).
    ``progress``: a bar on stderr, one step per point."""
    import sys

    import pandas as pd
    from tqdm import tqdm

    from missionsim import io

    items = study_points(grid, n_nodes, seed)
    bar = {"total": len(items), "desc": "channel study", "unit": "point", "file": sys.stderr,
           "disable": not progress}
    if jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs) as pool:
            rows = list(tqdm(pool.map(_run_one, items), **bar))
    else:
        rows = [_run_one(item) for item in tqdm(items, **bar)]
    table = pd.DataFrame(rows)
    out = Path(out)
    with io.atomic_dir(out, replaceable=io.holds("channel_study.csv",
                                                 "channel_study.parquet")) as work:
        paths = {"table": io.write_tables(work / "channel_study", table, formats)[0]}
        paths.update(plot_study(table, work))
    return table, io.moved(paths, work, out)


def plot_study(table, out) -> dict:
    """Throughput against offered load with the ALOHA curves; delivery and delay."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from missionsim import io

    g = np.linspace(0.01, max(4.0, float(table.G.max())), 300)
    n = int(table.n_nodes.iloc[0])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    styles = {"collision_ring": ("o", "collision rule, ring 1 km"),
              "sinr_ring": ("s", "SINR, ring 4 km (equal levels)"),
              "sinr_disc": ("^", "SINR, uniform annulus 2.7-4 km (capture)")}
    for ax, kind, theory, label in ((axes[0], "pure", pure_aloha_s, "G e^-2G"),
                                    (axes[1], "slotted", slotted_aloha_s, "G e^-G")):
        ax.plot(g, theory(g), "k-", lw=1.5, label=f"theory {label}")
        for suffix, (marker, text) in styles.items():
            rows = table[table.series == f"{kind}_{suffix}"].sort_values("G")
            if len(rows):
                ax.plot(rows.G, rows.S, marker=marker, ls="--", label=text)
        unit = "packet airtime" if kind == "pure" else "slot"
        ax.set_xlabel(f"offered load G (packets per {unit})")
        ax.set_title(f"{kind} ALOHA, {n} nodes -> 1 sink")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("throughput S at the sink (packets per unit)")
    fig.suptitle("Micro-Modem rate 5 (5,400 bps, one 256-byte frame, 0.88 s); SL 185 dB, "
                 "25 kHz, spherical + Thorp, Wenz noise (5 m/s wind, shipping 0.5); "
                 "nodes and sink 10 m deep", fontsize=9)
    fig.tight_layout()
    paths = {"throughput": io.write_png(Path(out) / "throughput.png", fig)}
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for name in table.series.unique():
        rows = table[table.series == name].sort_values("G")
        axes[0].plot(rows.G, rows.delivery, marker="o", label=name)
        axes[1].plot(rows.G, rows.delay_mean_s, marker="o", label=name)
    axes[0].set_ylabel("delivery ratio at the sink")
    axes[1].set_ylabel("mean delay of decoded packets (s)")
    for ax in axes:
        ax.set_xlabel("offered load G")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    paths["delivery_delay"] = io.write_png(Path(out) / "delivery_delay.png", fig)
    plt.close(fig)
    return paths
