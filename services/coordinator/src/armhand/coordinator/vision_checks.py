"""Check steps: whether vision sees an object where a sequence meant to leave it.

Only the position is compared (the distance between the detection's origin in the world and
the expected pose's): a cube put down turned is still put down there."""

from __future__ import annotations

from typing import Any

import numpy as np

from armhand.coordinator.vision import VisionTracker
from armhand.runtime import Refused
from armhand.schemas.coord import CheckResult

# How long a check waits for an image taken after the moves ended: a few frames of a camera
# at 10 Hz, and the coordinator's own freshness bound on a loaded camera PC.
SEEN_WITHIN_S = 2.0


async def check_seen_at(vision: VisionTracker, name: str, check: dict[str, Any], since: float,
                        timeout: float = SEEN_WITHIN_S) -> CheckResult:
    """`check`: a VisionCheck's map; `since`: when the moves before the check ended (UNIX s)."""
    label, limit = check["label"], float(check.get("within_mm", 10.0))
    at = np.asarray(check["at"], dtype=float)[:3]
    expected = "(" + ", ".join(f"{v:.1f}" for v in at) + ")"
    try:
        seen = await vision.seen_after(label, check.get("camera"), since, timeout)
    except Refused as error:
        return CheckResult(name=name, label=label, ok=False, error_mm=None, limit_mm=limit,
                           message=f"{label} not seen, expected at {expected} mm: {error.message}")
    where = seen.world[:3, 3]
    error_mm = float(np.linalg.norm(where - at))
    found = "(" + ", ".join(f"{v:.1f}" for v in where) + ")"
    if error_mm <= limit:
        message = f"{label} seen {error_mm:.1f} mm from {expected} mm (at most {limit:g} mm accepted)"
    else:
        message = (f"{label} seen at {found} mm, {error_mm:.1f} mm from where it should be, {expected} mm; "
                   f"at most {limit:g} mm is accepted")
    return CheckResult(name=name, label=label, ok=error_mm <= limit, error_mm=round(error_mm, 2), limit_mm=limit,
                       message=message)
