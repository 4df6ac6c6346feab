"""The random numbers of a point-mass batch: each run from its own streams, in blocks."""

from __future__ import annotations

import numpy as np

from missionsim import rng as rngmod

BLOCK = 32  # updates of random numbers drawn per run at a time


class Draws:
    """Random numbers of one run, drawn ahead in blocks from its own streams."""

    def __init__(self, root_seed: int, run: int, n: int, dims: int):
        self.sensor = rngmod.stream(root_seed, run, "sensor")
        self.position = rngmod.stream(root_seed, run, "position")
        self.heading = rngmod.stream(root_seed, run, "heading")
        self.n, self.dims = n, dims

    def block(self):
        n, d = self.n, self.dims
        return (self.sensor.uniform(-1, 1, (BLOCK, n)),
                self.position.uniform(-1, 1, (BLOCK, n, d)),
                self.heading.uniform(-1, 1, (BLOCK, n)))


def run_uniforms(root_seed: int, run: int, n: int, dims: int):
    """Update k's uniforms in [-1, 1] of one run, for k = 0, 1, 2, ...: (sensor (n,),
    position (n, dims), heading (n,)), the very numbers the engine draws for that run.

    Public: a reference implementation of the point-mass model (e.g. the plain baseline of
    ``benchmarks/bench_robustness.py``) draws the same errors with it, without knowing
    how the engine blocks its draws.
    """
    draws = Draws(root_seed, run, n, dims)
    k = 0
    while True:
        j = k % BLOCK
        if j == 0:
            sensor, position, heading = draws.block()
        yield sensor[j], position[j], heading[j]
        k += 1


class BatchDraws:
    """The draws of every run of a batch, one block of ``BLOCK`` updates at a time.

    ``at(k, idx)`` gives update k's (sensor (R, n), position (R, n, d), heading (R, n))
    uniforms in [-1, 1] for the runs ``idx``; a run draws its next block only while it is
    still running, so a run's numbers never depend on the rest of its batch.
    """

    def __init__(self, root_seed: int, runs: list[int], n: int, dims: int):
        self.runs = [Draws(root_seed, r, n, dims) for r in runs]
        size = len(runs)
        self.sensor = np.zeros((size, BLOCK, n))
        self.position = np.zeros((size, BLOCK, n, dims))
        self.heading = np.zeros((size, BLOCK, n))

    def at(self, k: int, idx: np.ndarray):
        j = k % BLOCK
        if j == 0:
            for r in idx:
                self.sensor[r], self.position[r], self.heading[r] = self.runs[r].block()
        return self.sensor[idx, j], self.position[idx, j], self.heading[idx, j]
