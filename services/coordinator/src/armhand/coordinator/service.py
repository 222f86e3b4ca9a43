"""The coordinator: `P/coord/cmd` (run, stop, status), progress on `P/coord/state`, events on
`P/coord/event`. It watches the devices' liveliness and events: losing the arm or the hand,
an alarm or a device error mid-sequence aborts the run and stops both devices.

It acts under its own identity (`identity`: its certificate CN or user name, see
armhand.runtime.identity) when it has one: its arm and hand commands and its lease token
then use the identity keys, which the router's ACL lets only the coordinator use."""

from __future__ import annotations

import asyncio
import contextlib
import time
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from armhand.coordinator.cell_config import CellConfig
from armhand.coordinator.hand_positioning import check_hand_positioned, unpositioned_servos
from armhand.coordinator.planning import ArmStart, PlannedStep, Planner
from armhand.coordinator.runner import Aborted, Runner
from armhand.coordinator.sequences import SequenceError, load_sequence, pick_and_place
from armhand.coordinator.vision import VisionTracker
from armhand.coordinator.vision_checks import check_seen_at
from armhand.kinematics import RV2A, wait_for_kernels
from armhand.kinematics.envelope import Envelope
from armhand.kinematics.motion import MotionParams
from armhand.runtime import Node, NoService, Refused, RequestTimeout
from armhand.runtime.latest_sample import LatestSample
from armhand.schemas import BadRequest, decode, decode_plain, encode, ops_of
from armhand.schemas.coord import (
    COORD_COMMANDS,
    CheckResult,
    CoordCommand,
    CoordState,
    CoordStatusReply,
    CoordStop,
    Run,
    Sequence,
)
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState

STATE_PERIOD_S = 0.2
# A hand state older than this no longer says where the fingers are (the hand server
# publishes one every poll cycle, 5 to 100 times a second).
HAND_STATE_STALE_S = 2.0
DEVICES = ("arm", "hand")


class Coordinator:
    """`envelope`: the cell's safety envelope every sequence is checked against (default: the
    packaged one); `robot`: the arm whose motion timing plans use (default: the packaged RV-2A)."""

    def __init__(self, node: Node, cell: CellConfig, sequences_dir: Path | None = None, *,
                 identity: str | None = None, envelope: Envelope | None = None, robot: RV2A | None = None) -> None:
        self.node = node
        self.keys = node.keys
        self.cell = cell
        self.sequences_dir = sequences_dir
        self.vision = VisionTracker(cell)
        self.planner = Planner(cell, self.vision, robot, envelope=envelope)
        self.runner = Runner(node, self._progress, identity, verify=self._verify)
        self.state = CoordState()
        self.alive: set[str] = set()
        # Both states arrive 30-100 times a second and a plan reads one: kept undecoded on
        # Zenoh's thread (no wake-up of the loop per state), decoded when read.
        self._arm_state: LatestSample | None = None
        self._hand_state: LatestSample | None = None
        self._task: asyncio.Task | None = None
        self._plan: list[PlannedStep] = []
        self._started = 0.0
        self._state_pub = node.publisher(self.keys.coord_state)
        self._event_pub = node.publisher(self.keys.coord_event, reliable=True)

    async def run(self, stop: asyncio.Event) -> None:
        node, keys = self.node, self.keys
        node.subscribe(keys.vision_objects("*"), self.vision.on_objects)
        self._arm_state = node.keep_latest(keys.arm_state)
        self._hand_state = node.keep_latest(keys.hand_state)
        node.subscribe(keys.arm_event, self._on_device_event)
        node.subscribe(keys.hand_event, self._on_device_event)
        node.watch_alive(keys.alive("*"), self._on_alive)
        # The dead-man token for the motion lease the coordinator takes while a sequence runs.
        node.declare_token(self.runner.lease_token)
        node.serve(keys.coord_cmd, self.handle, CoordCommand, ops=ops_of(*COORD_COMMANDS))
        try:
            while not stop.is_set():
                self._publish()
                try:
                    async with asyncio.timeout(STATE_PERIOD_S):
                        await stop.wait()
                except TimeoutError:
                    pass
        finally:
            if self._task and not self._task.done():
                await self._abort("not_ready", "the coordinator is shutting down")

    # -- inputs -------------------------------------------------------------------------

    @property
    def arm_state(self) -> dict[str, Any] | None:
        """The arm's latest state as published (None before the first, or if unreadable)."""
        sample = None if self._arm_state is None else self._arm_state.latest
        if sample is None:
            return None
        try:
            state = decode_plain(sample.payload)
        except msgspec.DecodeError:
            return None
        return state if isinstance(state, dict) else None

    def _hand_posture(self) -> np.ndarray | None:
        """The hand's joints as its latest state reports them (NaN: no known position), or
        None without a fresh state from a connected hand."""
        sample = None if self._hand_state is None else self._hand_state.latest
        if sample is None or time.monotonic() - sample.received_at > HAND_STATE_STALE_S:
            return None
        try:
            state = decode(sample.payload, HandState)
        except BadRequest:
            return None
        return np.array(state.q, dtype=float) if state.connected else None

    def _on_alive(self, key: str, alive: bool) -> None:
        service = key.rsplit("/", 1)[-1]
        (self.alive.add if alive else self.alive.discard)(service)
        if not alive and service in DEVICES and self._running():
            asyncio.get_running_loop().create_task(
                self._abort("not_ready", f"the {service} server was lost (its liveliness token is gone)")
            )

    def _on_device_event(self, key: str, payload: bytes) -> None:
        event = decode_plain(payload)
        if self._running() and event.get("kind") in ("alarm", "error", "disconnected", "fault"):
            device = key.split("/")[-2]
            asyncio.get_running_loop().create_task(
                self._abort("device_error", f"{device} {event.get('kind')}: {event.get('message')}")
            )

    # -- commands -----------------------------------------------------------------------

    async def handle(self, command: Any) -> Any:
        if isinstance(command, Run):
            return await self._start(command)
        if isinstance(command, CoordStop):
            was_running = self._running()
            if was_running:
                await self._abort("stopped", "stop requested")
            else:
                await self.runner.stop_devices()
            return {"was_running": was_running}
        return CoordStatusReply(state=self.state)

    def _resolve(self, command: Run) -> Sequence:
        if command.sequence is not None:
            return command.sequence
        name = command.name
        if name == "pick" or name.startswith("pick:"):
            label = name.partition(":")[2] or "cube"
            return pick_and_place(self.cell, label)
        if self.sequences_dir is not None:
            for suffix in (".toml", ".json"):
                path = self.sequences_dir / f"{name}{suffix}"
                if path.exists():
                    try:
                        return load_sequence(path)
                    except SequenceError as error:
                        raise Refused("bad_request", str(error)) from None
        known = ["pick", "pick:<label>"] + sorted(
            p.stem for p in (self.sequences_dir or Path("/nonexistent")).glob("*.*ml")
        )
        raise Refused("bad_request", f"no stored sequence {name!r}; known: {', '.join(known)}")

    async def _start(self, command: Run) -> dict[str, Any]:
        if self._running():
            raise Refused(
                "busy",
                f"sequence {self.state.sequence!r} is running (step {self.state.step} of {self.state.steps}); "
                "send stop first",
            )
        missing = [d for d in DEVICES if d not in self.alive]
        if missing:
            raise Refused(
                "not_ready", f"{' and '.join(missing)} server{'s are' if len(missing) > 1 else ' is'} not running"
            )
        sequence = self._resolve(command)
        if not wait_for_kernels(0):  # a run in the first second: the planner's kernels are still loading
            await asyncio.to_thread(wait_for_kernels)
        start = self._arm_start()
        lo, hi = await self._hand_limits()
        # Last before planning, so that the detections the plan takes are as fresh as the
        # camera makes them (a slow hand reply must not age them past max_age_s).
        for step in sequence.steps:
            if step.vision is not None:
                await self.vision.wait_fresh(step.vision.label, step.vision.camera)
        steps = self.planner.plan(sequence, start, lo, hi)
        check_hand_positioned(steps, await unpositioned_servos(self.node, self.runner.cmd_keys["hand"]))
        try:
            await self.runner.acquire_lease()
        except Aborted as error:
            await self.runner.release_lease()
            raise Refused(error.code, f"{error.reason}; nothing was moved") from None
        self._plan = steps
        self._started = time.monotonic()
        self.state = CoordState(state="running", sequence=sequence.name, step=0, steps=len(steps),
                                remaining_s=sum(s.seconds for s in steps), predicted_s=sum(s.seconds for s in steps))
        self._task = asyncio.get_running_loop().create_task(self._execute(sequence.name, steps))
        self._emit(
            "started", f"sequence {sequence.name!r}: {len(steps)} steps", data={"predicted_s": self.state.remaining_s}
        )
        return {"sequence": sequence.name, "steps": len(steps), "predicted_s": self.state.remaining_s}

    def _arm_start(self) -> ArmStart:
        s = self.arm_state
        if s is None or not s.get("connected"):
            raise Refused(
                "not_ready", "no state from a connected arm yet; is the arm server up and its controller connected?"
            )
        q = np.array(s["q"], dtype=float)
        tool = None if not any(s.get("tool") or []) else np.array(s["tool"], dtype=float)
        base = None if not any(s.get("base") or []) else np.array(s["base"], dtype=float)
        acc, dec = (s.get("accel") or [100, 100])[:2]
        spd = s.get("spd") or MotionParams().spd
        params = MotionParams(spd=spd, ovrd=s.get("ovrd", 100), jovrd=s.get("jovrd", 100), acc=acc, dec=dec)
        return ArmStart(q=q, tool=tool, base=base, params=params, hand=self._hand_posture())

    async def _hand_limits(self) -> tuple[np.ndarray, np.ndarray]:
        try:
            reply = decode_plain(
                await self.node.request(self.runner.cmd_keys["hand"], encode({"op": "limits"}), timeout=3.0)
            )
        except (NoService, RequestTimeout, Refused) as error:
            raise Refused("not_ready", f"the hand server did not give its joint ranges: {error}") from None
        return np.array(reply["lo"], dtype=float), np.array(reply["hi"], dtype=float)

    # -- execution ----------------------------------------------------------------------

    def _running(self) -> bool:
        return self._task is not None and not self._task.done()

    async def _execute(self, name: str, steps: list[PlannedStep]) -> None:
        # Every way out releases the motion lease once: here after success, in
        # _finish_aborted otherwise (also when _abort cancelled this task).
        try:
            await self.runner.run(steps)
        except Aborted as error:
            await self._finish_aborted(error.code, error.reason)
            return
        except Exception as error:  # a bug mid-sequence must still stop both devices and say why
            self.node.log.error("sequence_failed", exc_info=True)
            await self._finish_aborted("internal", f"{type(error).__name__}: {error}")
            return
        await self.runner.release_lease()
        elapsed = time.monotonic() - self._started
        predicted = self._predicted_s()
        self.state = CoordState(
            state="done", sequence=name, step=len(steps), steps=len(steps), elapsed_s=elapsed, remaining_s=0.0,
            predicted_s=predicted, step_times=list(self.runner.step_times), checks=list(self.runner.checks),
        )
        checked = "".join(f"; {check.name}: {check.message}" for check in self.runner.checks)
        self._emit("done", f"sequence {name!r} done in {elapsed:.2f} s ({predicted:.2f} s predicted){checked}",
                   data={"elapsed_s": elapsed, "predicted_s": predicted})
        self._publish()

    async def _abort(self, code: str, reason: str) -> None:
        task = self._task
        if task is None or task.done():
            return
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        await self._finish_aborted(code, reason)

    async def _finish_aborted(self, code: str, reason: str) -> None:
        if self.state.state == "aborted":
            return
        unstopped = await self.runner.stop_devices()
        await self.runner.release_lease()
        elapsed = time.monotonic() - self._started
        self.state = CoordState(
            state="aborted",
            sequence=self.state.sequence,
            step=self.state.step,
            steps=self.state.steps,
            elapsed_s=elapsed,
            remaining_s=None,
            reason=f"{code}: {reason}",
            predicted_s=self.state.predicted_s,
            step_times=list(self.runner.step_times),
            checks=list(self.runner.checks),
        )
        detail = f"; could not stop {', '.join(unstopped)}" if unstopped else ""
        self._emit("aborted", f"sequence {self.state.sequence!r} aborted at step {self.state.step}: {reason}{detail}",
                   level="error", data={"code": code, "reason": reason})
        self._publish()

    def _progress(self, index: int) -> None:
        remaining = sum(s.seconds for s in self._plan[index:])
        self.state = CoordState(state="running", sequence=self.state.sequence, step=index + 1, steps=len(self._plan),
                                elapsed_s=time.monotonic() - self._started, remaining_s=remaining,
                                predicted_s=self._predicted_s(), step_times=self.runner.step_times,
                                checks=self.runner.checks)
        step = self._plan[index]
        self._emit(
            "progress", f"step {index + 1}/{len(self._plan)}: {step.name}", data={"step": index + 1, "name": step.name}
        )
        self._publish()

    async def _verify(self, step: PlannedStep, since: float) -> CheckResult:
        assert step.check is not None  # the runner verifies check steps only
        return await check_seen_at(self.vision, step.name, step.check, since)

    def _predicted_s(self) -> float:
        """The sequence's predicted time: its steps' as the devices predicted them once they
        accepted them, the plan's before."""
        times = self.runner.step_times
        if len(times) == len(self._plan):
            return round(sum(t.predicted_s for t in times), 4)
        return round(sum(s.seconds for s in self._plan), 4)

    def _publish(self) -> None:
        if self.state.state == "running":
            self.state.elapsed_s = time.monotonic() - self._started
        self._state_pub.publish(self.state)

    def _emit(self, kind: str, message: str, *, level: str = "info", data: dict | None = None) -> None:
        self._event_pub.publish(Event(kind=kind, level=level, message=message, data=data or {}))  # type: ignore[arg-type]
