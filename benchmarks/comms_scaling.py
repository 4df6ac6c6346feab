"""How the comms cost grows with team size (fake nodes, no mission).

For each protocol and team size, a team of ``missionsim.comms.checker.FakeNode`` s (random
starts within 1.5 km, 1 m/s, one reading every 5 s announced to the protocol) runs for one
simulated hour; the table gives the wall time, the speed against real time, the channel's
work (broadcasts and scheduled receptions), and the cost per simulated second relative to
the 10-vehicle run of the same protocol, measured in this run. Run:

    python benchmarks/comms_scaling.py [--sizes 10 20 50 100] [--hours 1]
"""

from __future__ import annotations

import argparse
import gc
import time

import numpy as np
import simpy

from missionsim.comms import Channel, ChannelSpec, CommsSpec, make_packet
from missionsim.comms.checker import FakeNode, run_team
from missionsim.log import Recorder


def measure(kind: str, n: int, duration_s: float, repeat: int = 1) -> tuple[float, dict]:
    best = float("inf")
    for _ in range(repeat):
        gc.collect()  # earlier runs' reference cycles must not be scanned inside this one
        t0 = time.perf_counter()
        run = run_team(CommsSpec(protocol={"kind": kind}), n_nodes=n, duration_s=duration_s,
                       area_m=1500.0, data_period_s=5.0)
        best = min(best, time.perf_counter() - t0)
    stats = dict(run.stats)
    stats["scheduled"] = stats["receptions"] + stats["losses"] + stats["collisions"]
    return best, stats


def channel_only(n: int, duration_s: float) -> tuple[float, int]:
    """One node broadcasts back to back to n - 1 static listeners: the channel's own cost."""
    env = simpy.Environment()
    spec = ChannelSpec()
    layout = np.random.default_rng(n)
    nodes = [FakeNode(env, i, spec, (*layout.uniform(0, 1500.0, 2), -10.0)) for i in range(n)]
    channel = Channel(env, spec, nodes, np.random.default_rng(0), Recorder())
    pkt = make_packet(spec, sender=0, seq=0, readings=np.zeros((4, 4)),
                      reading_times=np.zeros(4), t_created=0.0)

    def talker():
        while True:
            yield channel.transmit(0, pkt)

    env.process(talker())
    gc.collect()
    t0 = time.perf_counter()
    env.run(until=duration_s)
    return time.perf_counter() - t0, channel.stats["receptions"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 20, 50, 100])
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--kinds", nargs="+", default=["round_robin", "tdma", "aloha",
                                                        "event_triggered", "ideal"])
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    duration = 3600.0 * args.hours
    print(f"{'protocol':<16}{'N':>5}{'wall s':>9}{'x real':>10}{'bcasts':>8}"
          f"{'recv':>9}{'cost/N vs N0':>14}{'cost vs N0':>12}")
    for kind in args.kinds:
        base = None
        for n in args.sizes:
            wall, st = measure(kind, n, duration, args.repeat)
            if base is None:
                base = (wall, n)
            ratio = wall / base[0]
            print(f"{kind:<16}{n:>5}{wall:>9.3f}{duration / wall:>10.0f}{st['broadcasts']:>8}"
                  f"{st['scheduled']:>9}{ratio / (n / base[1]):>14.2f}{ratio:>12.2f}")
    print()
    print(f"{'channel only':<16}{'N':>5}{'wall s':>9}{'x real':>10}{'recv':>9}"
          f"{'us/recv':>9}{'vs N0':>8}")
    base = None
    for n in args.sizes:
        wall, recv = channel_only(n, duration)
        per = 1e6 * wall / recv
        base = base or per
        print(f"{'back-to-back':<16}{n:>5}{wall:>9.3f}{duration / wall:>10.0f}{recv:>9}"
              f"{per:>9.2f}{per / base:>8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
