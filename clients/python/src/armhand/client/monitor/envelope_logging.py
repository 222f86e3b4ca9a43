"""The cell's safety envelope in Rerun: the keep-out volumes (translucent red boxes and
cylinders, a half-space as a translucent patch of its plane) and the workspace (a grey
wire box), static, in the world frame, from the same envelope file the arm server and
the coordinator check against."""

from __future__ import annotations

import re

import numpy as np
import rerun as rr

from armhand.client.monitor import entity_paths as paths
from armhand.client.monitor.spatial import METRES_PER_MM
from armhand.kinematics.envelope import Box, Cylinder, Envelope, HalfSpace, Workspace

__all__ = ["log_envelope", "volume_path"]

KEEP_OUT_COLOUR = (220, 40, 40, 70)
PLANE_COLOUR = (150, 110, 70, 90)
WORKSPACE_COLOUR = (150, 150, 150, 255)
# A half-space without a workspace to bound it is drawn this far around its plane's point
# nearest the origin (mm).
PLANE_HALF_SIZE_MM = 1000.0


def volume_path(name: str) -> str:
    """Where a keep-out volume goes: /world/envelope/keep_out/<name>, the name made an entity
    path part ('camera stand' -> 'camera_stand')."""
    return f"{paths.ENVELOPE_KEEP_OUT}/{re.sub(r'[^A-Za-z0-9_-]+', '_', name).strip('_') or 'volume'}"


def log_envelope(rec: rr.RecordingStream, envelope: Envelope) -> None:
    for volume in envelope.keep_out:
        path = volume_path(volume.name)
        rec.log(path, rr.CoordinateFrame(paths.WORLD_FRAME), static=True)
        if isinstance(volume, Box):
            rec.log(path, rr.Boxes3D(mins=[volume.lo * METRES_PER_MM], sizes=[(volume.hi - volume.lo) * METRES_PER_MM],
                                     colors=[KEEP_OUT_COLOUR], fill_mode="solid", labels=[volume.name]), static=True)
        elif isinstance(volume, Cylinder):
            center = [volume.center[0], volume.center[1], 0.5 * (volume.z_lo + volume.z_hi)]
            rec.log(path, rr.Cylinders3D(lengths=[(volume.z_hi - volume.z_lo) * METRES_PER_MM],
                                         radii=[volume.radius * METRES_PER_MM],
                                         centers=[np.array(center) * METRES_PER_MM], colors=[KEEP_OUT_COLOUR],
                                         fill_mode="solid", labels=[volume.name]), static=True)
        elif isinstance(volume, HalfSpace):
            corners = _plane_patch(volume, envelope.workspace) * METRES_PER_MM
            rec.log(path, rr.Mesh3D(vertex_positions=corners, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                                    albedo_factor=PLANE_COLOUR), static=True)
            rec.log(f"{path}/outline", rr.CoordinateFrame(paths.WORLD_FRAME), static=True)
            rec.log(f"{path}/outline", rr.LineStrips3D([np.vstack([corners, corners[:1]])], colors=[PLANE_COLOUR[:3]],
                                                       labels=[volume.name]), static=True)
    if envelope.workspace is not None:
        _log_workspace(rec, envelope.workspace)


def _log_workspace(rec: rr.RecordingStream, workspace: Workspace) -> None:
    path = paths.ENVELOPE_WORKSPACE
    rec.log(path, rr.CoordinateFrame(paths.WORLD_FRAME), static=True)
    rec.log(path, rr.Boxes3D(mins=[workspace.lo * METRES_PER_MM], sizes=[(workspace.hi - workspace.lo) * METRES_PER_MM],
                             colors=[WORKSPACE_COLOUR], fill_mode="majorwireframe", labels=[workspace.name]),
            static=True)


def _plane_patch(plane: HalfSpace, workspace: Workspace | None) -> np.ndarray:
    """Four corners (4, 3) in mm of a square of the plane: around the workspace's centre
    projected onto the plane and as wide as the workspace, else around the plane's point
    nearest the origin."""
    n = plane.normal
    if workspace is not None:
        middle = 0.5 * (workspace.lo + workspace.hi)
        half = 0.5 * float(np.max(workspace.hi - workspace.lo))
    else:
        middle, half = np.zeros(3), PLANE_HALF_SIZE_MM
    centre = middle - (middle @ n - plane.offset) * n
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return np.array([centre + half * (su * u + sv * v) for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
