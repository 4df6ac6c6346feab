"""The point-mass robustness model of II.C (``engine``), its position-error models
(``positions``), its bounds (``bounds``). ``run_uniforms`` (a run's random numbers, update
by update) and ``rotate`` (the heading error's rotation) are public for reference
implementations that must draw the same errors."""

from missionsim.pointmass.bounds import lower_bound, oracle_bound  # noqa: F401
from missionsim.pointmass.draws import run_uniforms  # noqa: F401
from missionsim.pointmass.engine import BatchResult, RunSpec, simulate  # noqa: F401
from missionsim.pointmass.geometry import rotate  # noqa: F401
