"""A simulated camera: publishes one object as a vision client would, where the simulated
world has it (vision_sim_world): on the table, in the hand once grasped, on the table
again where the hand let it go.

It follows the arm's and the hand's published states: the palm is the arm's tool pose
brought to the cell's grasping TOOL (whatever TOOL the arm has set), the hand's joints say
how far it has closed. The object's world pose goes into the camera frame through the
inverse of the camera's configured extrinsics, so the coordinator's camera-to-world
mapping is exercised for real."""

from __future__ import annotations

import asyncio
import time

import numpy as np

from armhand.coordinator.cell_config import CellConfig
from armhand.coordinator.vision_sim_world import Grasp, SimulatedObject
from armhand.kinematics import invert_transform, matrix_to_xyzabc, xyzabc_to_matrix
from armhand.runtime import Node
from armhand.schemas import BadRequest, decode
from armhand.schemas.arm import ArmState
from armhand.schemas.hand import HandState
from armhand.schemas.vision import VisionObject, VisionObjects

IMAGE_LATENCY_S = 0.03  # a camera's exposure-to-publication delay, simulated


def cell_grasps(cell: CellConfig) -> list[Grasp]:
    """The cell's grasp shapes that have a grasp offset, each with that offset."""
    return [Grasp(name, np.array(cell.shapes[name], dtype=float), xyzabc_to_matrix(np.array(offset)))
            for name, offset in sorted(cell.grasp_offsets.items()) if name in cell.shapes]


def palm_in_world(state: ArmState, grasping_tool: tuple[float, ...] | None) -> np.ndarray | None:
    """The palm's pose from an arm state: its tool pose with the arm's TOOL taken off and the
    cell's grasping TOOL put on (None while the state has no pose)."""
    if not state.connected or not np.all(np.isfinite(state.pose)):
        return None
    flange = xyzabc_to_matrix(np.array(state.pose)) @ invert_transform(xyzabc_to_matrix(np.array(state.tool)))
    return flange if grasping_tool is None else flange @ xyzabc_to_matrix(np.array(grasping_tool))


class SimulatedCamera:
    def __init__(self, node: Node, cell: CellConfig, *, camera: str = "cam0", label: str = "cube",
                 at: tuple[float, float, float, float] = (350.0, 0.0, 30.0, 0.0), rate_hz: float = 10.0,
                 moving_mm: float = 0.0, period_s: float = 20.0, follow_hand: bool = True) -> None:
        self.node = node
        self.cell = cell
        self.camera = camera
        self.label = label
        self.rate_hz = rate_hz
        self.world = SimulatedObject(at, cell_grasps(cell) if follow_hand else [], moving_mm=moving_mm,
                                     period_s=period_s, t0=time.time())
        self.world_to_camera = invert_transform(cell.camera(camera))
        self._publisher = node.publisher(node.keys.vision_objects(camera))
        self._palm: np.ndarray | None = None
        self._palm_from: tuple | None = None  # the arm state's fields the palm was computed from
        self._hand = node.keep_latest(node.keys.hand_state) if follow_hand else None
        self._hand_q_of: tuple[int, np.ndarray | None] = (0, None)  # (sample count, joints)
        # What the world last followed: at rest the states repeat, and nothing can change.
        self._followed: tuple[np.ndarray | None, np.ndarray | None] | None = None
        if follow_hand:
            # The arm publishes a few states a second while it moves, about 30 at rest: each
            # one is a moment to grasp or let go at. The hand's ~90 a second are only read.
            node.subscribe(node.keys.arm_state, self._on_arm_state)

    def _on_arm_state(self, _key: str, payload: bytes) -> None:
        try:
            state = decode(payload, ArmState)
        except BadRequest:
            return  # a publication this camera cannot read changes nothing it sees
        palm_from = (state.connected, tuple(state.pose), tuple(state.tool))
        if palm_from != self._palm_from:  # at rest the arm republishes the same pose ~30 times a second
            self._palm, self._palm_from = palm_in_world(state, self.cell.tool), palm_from
        self._follow(time.time())

    def _hand_q(self) -> np.ndarray | None:
        sample = None if self._hand is None else self._hand.latest
        if sample is None:
            return None
        if sample.count == self._hand_q_of[0]:
            return self._hand_q_of[1]
        try:
            state = decode(sample.payload, HandState)
        except BadRequest:
            q = None
        else:
            q = np.array(state.q, dtype=float) if state.connected else None
        if q is not None and self._hand_q_of[1] is not None and np.array_equal(q, self._hand_q_of[1], equal_nan=True):
            q = self._hand_q_of[1]  # the same joints: the same object, so the world sees no change
        self._hand_q_of = (sample.count, q)
        return q

    def _follow(self, t: float) -> None:
        if self._hand is None:
            return
        hand_q = self._hand_q()
        # The same palm and joints as last time change nothing, unless the object moves on its own.
        last = self._followed
        if last is not None and last[0] is self._palm and last[1] is hand_q and not self.world.moving_mm:
            return
        self._followed = (self._palm, hand_q)
        self.world.update(t, self._palm, hand_q)

    def object_in_world(self, t: float) -> np.ndarray:
        return self.world.pose(t)

    def frame(self) -> VisionObjects:
        now = time.time()
        self._follow(now)  # the hand may have opened since the arm's last state
        image_t = now - IMAGE_LATENCY_S
        in_camera = self.world_to_camera @ self.object_in_world(image_t)
        obj = VisionObject(id="1", label=self.label, score=0.97, pose=matrix_to_xyzabc(in_camera).tolist())
        return VisionObjects(camera=self.camera, image_t=image_t, objects=[obj])

    async def run(self, stop: asyncio.Event) -> None:
        period = 1.0 / self.rate_hz
        while not stop.is_set():
            self._publisher.publish(self.frame())
            try:
                async with asyncio.timeout(period):
                    await stop.wait()
            except TimeoutError:
                pass
