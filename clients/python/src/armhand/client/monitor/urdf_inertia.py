"""Mass and inertia of each link, estimated from its collision capsules.

Neither description gives masses, so these are estimates, and the URDF says so: a device's
total mass is spread over its bodies in proportion to their volume (one uniform density
per device), and each link's inertia is that of its capsules, solid and uniform. Where two
capsules of one link meet (the elbow and the forearm, the palm and the knuckles) their
overlap is counted twice: a few per cent of that link, well inside what a uniform density
gets wrong anyway. A sum of solids' inertias is always physically valid (positive
definite, each principal moment at most the sum of the other two), which a simulator checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armhand.client.monitor.spatial import METRES_PER_MM, rotation_aligning_z
from armhand.client.monitor.urdf_bodies import Capsule

FloatArray = NDArray[np.float64]

__all__ = ["ARM_MASS_KG", "HAND_MASS_KG", "Inertial", "estimate_inertials"]

# The RV-2A's catalogue mass (arm with its base, no cables): about 17 kg.
ARM_MASS_KG = 17.0
# The TALOS hand: 15 SG90 servos (9 g) and one HS-225BB (31 g), the printed palm and
# phalanges and the HANDHUB bracket: about 0.5 kg.
HAND_MASS_KG = 0.5


@dataclass(frozen=True)
class Inertial:
    """A link's mass (kg), its centre of mass (mm, link frame) and its inertia tensor about
    that centre in the link's axes (kg m^2); `density` (kg/m^3) is the one it was made with."""

    link: str
    mass: float
    centre: FloatArray
    tensor: FloatArray
    density: float


def estimate_inertials(capsules: Sequence[Capsule], total_mass_kg: float) -> list[Inertial]:
    """One Inertial per link of `capsules`, sharing `total_mass_kg` by volume (link order kept)."""
    if not capsules:
        return []
    if not (math.isfinite(total_mass_kg) and total_mass_kg > 0.0):
        raise ValueError(f"a total mass must be a positive number of kg, got {total_mass_kg!r}")
    volume_m3 = sum(c.volume for c in capsules) * METRES_PER_MM**3
    density = total_mass_kg / volume_m3
    by_link: dict[str, list[Capsule]] = {}
    for capsule in capsules:
        by_link.setdefault(capsule.link, []).append(capsule)
    return [_combine(link, [_solid(c, density) for c in parts], density) for link, parts in by_link.items()]


def _solid(capsule: Capsule, density: float) -> tuple[float, FloatArray, FloatArray]:
    """Mass, centre (m) and inertia about the centre (link axes) of a solid capsule."""
    r = capsule.radius * METRES_PER_MM
    h = capsule.length * METRES_PER_MM
    cylinder = density * math.pi * r * r * h
    spheres = density * 4.0 / 3.0 * math.pi * r**3  # the two end caps together
    axial = cylinder * r * r / 2.0 + spheres * 2.0 * r * r / 5.0
    # Each cap: its own moment (83/320) m r^2 about its centroid, which lies 3r/8 beyond the
    # cylinder's end: moved to the capsule's centre, both caps give m_s (2r^2/5 + h^2/4 + 3hr/8).
    transverse = (cylinder * (h * h / 12.0 + r * r / 4.0)
                  + spheres * (2.0 * r * r / 5.0 + h * h / 4.0 + 3.0 * h * r / 8.0))
    start = capsule.start * METRES_PER_MM
    end = capsule.end * METRES_PER_MM
    R = rotation_aligning_z(end - start) if h > 0.0 else np.eye(3)
    tensor = R @ np.diag([transverse, transverse, axial]) @ R.T
    return cylinder + spheres, 0.5 * (start + end), tensor


def _combine(link: str, solids: list[tuple[float, FloatArray, FloatArray]], density: float) -> Inertial:
    mass = sum(m for m, _, _ in solids)
    centre = sum((m * c for m, c, _ in solids), np.zeros(3)) / mass
    tensor = np.zeros((3, 3))
    for m, c, own in solids:
        d = c - centre
        tensor += own + m * (float(d @ d) * np.eye(3) - np.outer(d, d))  # parallel axis theorem
    tensor = 0.5 * (tensor + tensor.T)
    return Inertial(link, mass, centre / METRES_PER_MM, tensor, density)
