"""Kane dynamics of the Ranger AUV, eqs. 4.27-4.30 of the thesis.

Generalized speeds (eq. 4.9): u1 = heading rate, u2 = pitch rate, u3 = forward speed.
The thrust acts at the tail, a lever arm L behind the centre of mass, with body-axis
components F = f1 b1 + f2 b2 + f3 b3 (eq. 4.14); its moment is M = -L b1 x F =
f3 L b2 - f2 L b3 (eq. 4.15; the thesis prints ``f3 L b1``, but only the b2 form
gives the generalized active forces it uses in eq. 4.17). Kane's equations (eq. 4.27):

    -f2 L cos(beta) = u1' (Ia sin^2 beta + It cos^2 beta) + 2 sin(beta) cos(beta) u1 u2 (Ia - It)
     f3 L           = It u2' - (Ia - It) u1^2 sin(beta) cos(beta)
     f1             = m u3'

Solved for the forces this is eq. 4.28, except that the printed eq. 4.28 carries a
``+`` before the ``2 sin(beta) cos(beta) u1 u2 (Ia - It)`` term of f2: dividing eq. 4.27a by
``-L cos(beta)`` negates *both* terms. The thrust and the two deflections follow from
eq. 4.29, ``f1 = Th cos(phi) cos(psi)``, ``f2 = Th sin(phi) cos(psi)``, ``f3 = -Th sin(psi)``,
whose inverse is ``Th = |F|``, ``psi = atan2(-f3, hypot(f1, f2))``, ``phi = atan2(f2, f1)``
(the printed eq. 4.30 is not this inverse; see docs/planning.md).
"""

from __future__ import annotations

import numpy as np

from missionsim.vehicle.params import RANGER, VehicleSpec


def _inertia_terms(spec: VehicleSpec):
    return spec.axial_inertia_kg_m2, spec.transverse_inertia_kg_m2, spec.propeller_arm_m


def body_forces(beta: np.ndarray, speeds: np.ndarray, rates: np.ndarray,
                spec: VehicleSpec = RANGER) -> np.ndarray:
    """Body-axis thrust components (f1, f2, f3) in N from eq. 4.27 (corrected eq. 4.28).

    ``beta`` (...,) pitch in rad; ``speeds`` (..., 3) generalized speeds u; ``rates``
    (..., 3) their time derivatives. Singular at beta = +-pi/2 (cos beta = 0), where the
    heading equation loses the f2 lever.
    """
    ia, it, arm = _inertia_terms(spec)
    beta = np.asarray(beta, dtype=float)
    u1, u2 = speeds[..., 0], speeds[..., 1]
    du1, du2, du3 = rates[..., 0], rates[..., 1], rates[..., 2]
    sb, cb = np.sin(beta), np.cos(beta)
    lhs1 = du1 * (ia * sb**2 + it * cb**2) + 2.0 * sb * cb * u1 * u2 * (ia - it)
    lhs2 = it * du2 - (ia - it) * u1**2 * sb * cb
    f1 = spec.mass_kg * du3
    f2 = -lhs1 / (arm * cb)
    f3 = lhs2 / arm
    return np.stack([f1, f2, f3], axis=-1)


def speed_rates(beta: np.ndarray, speeds: np.ndarray, forces: np.ndarray,
                spec: VehicleSpec = RANGER) -> np.ndarray:
    """Forward Kane dynamics: du/dt from the body forces (eq. 4.27 solved for u')."""
    ia, it, arm = _inertia_terms(spec)
    beta = np.asarray(beta, dtype=float)
    u1, u2 = speeds[..., 0], speeds[..., 1]
    f1, f2, f3 = forces[..., 0], forces[..., 1], forces[..., 2]
    sb, cb = np.sin(beta), np.cos(beta)
    du1 = (-f2 * arm * cb - 2.0 * sb * cb * u1 * u2 * (ia - it)) / (ia * sb**2 + it * cb**2)
    du2 = (f3 * arm + (ia - it) * u1**2 * sb * cb) / it
    du3 = f1 / spec.mass_kg
    return np.stack([du1, du2, du3], axis=-1)


def forces_from_thrust(thrust_n, phi_rad, psi_rad) -> np.ndarray:
    """Body forces from thrust and deflections, eq. 4.29."""
    thrust_n, phi_rad, psi_rad = np.broadcast_arrays(
        np.asarray(thrust_n, float), np.asarray(phi_rad, float), np.asarray(psi_rad, float))
    cp = np.cos(psi_rad)
    return np.stack([thrust_n * np.cos(phi_rad) * cp, thrust_n * np.sin(phi_rad) * cp,
                     -thrust_n * np.sin(psi_rad)], axis=-1)


def thrust_and_deflections(forces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(thrust N >= 0, horizontal deflection phi, vertical deflection psi) from eq. 4.29.

    The exact inverse of :func:`forces_from_thrust`: ``Th = |F|``, ``psi`` in
    [-pi/2, pi/2], ``phi`` in (-pi, pi]. At zero force all three are 0.
    """
    forces = np.asarray(forces, dtype=float)
    f1, f2, f3 = forces[..., 0], forces[..., 1], forces[..., 2]
    thrust = np.sqrt(f1**2 + f2**2 + f3**2)
    psi = np.arctan2(-f3, np.hypot(f1, f2))
    phi = np.arctan2(f2, f1)
    return thrust, phi, psi


def node_speeds_and_rates(times: np.ndarray, controls: np.ndarray):
    """Generalized speeds and their rates at the nodes of a manoeuvre.

    Piecewise-constant controls (N-1 rows for N nodes) are mapped to the nodes by
    averaging the two adjacent intervals (the end nodes take their interval's value);
    rates are second-order finite differences in time (``numpy.gradient``).
    """
    times = np.asarray(times, dtype=float)
    controls = np.asarray(controls, dtype=float)
    if len(controls) == len(times) - 1:
        inner = 0.5 * (controls[1:] + controls[:-1])
        speeds = np.vstack([controls[:1], inner, controls[-1:]])
    elif len(controls) == len(times):
        speeds = controls
    else:
        raise ValueError(f"{len(controls)} control rows for {len(times)} nodes")
    rates = np.gradient(speeds, times, axis=0)
    return speeds, rates


def manoeuvre_actuation(times, states, controls, spec: VehicleSpec = RANGER) -> dict:
    """Body forces, thrust and deflections the vehicle needs at each node of a manoeuvre."""
    speeds, rates = node_speeds_and_rates(times, controls)
    forces = body_forces(np.asarray(states)[:, 1], speeds, rates, spec)
    thrust, phi, psi = thrust_and_deflections(forces)
    return {"forces_n": forces, "thrust_n": thrust, "phi_rad": phi, "psi_rad": psi}
