"""The timing fit on moves seen through the simulated controller's own state, on an exact
clock (the controller driven directly, no pty): it recovers a timing it is not told, keeps
what no move measured, and shrugs off a sample or a start whose time is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from armhand.arm.simulator.controller import CR1Controller
from armhand.kinematics import MotionParams
from armhand.kinematics.motion import MotionTiming, timed_arm
from armhand.kinematics.motion.timing_fit import (
    MoveRecord,
    fit_timing,
    predicted_running_s,
    running_interval,
    settle_bounds,
)

HIDDEN = MotionTiming.nominal().with_values({
    "joint_speed": [141.0, 163.0, 170.0, 251.0, 166.0, 312.0], "accel_s": 0.23, "decel_s": 0.16, "settle_s": 0.09})
READY_Q = (0.0, 30.0, 100.0, 0.0, 45.0, 0.0)
JPOSF_S, DSTATE_S = 0.13, 0.1  # one exchange each, as at 9600 baud with the 100 ms rule


class Polled:
    """The simulated controller asked at exact times, the way the calibration polls."""

    def __init__(self, timing: MotionTiming) -> None:
        self.controller = CR1Controller(robot=timed_arm(timing), initial_q=READY_Q)
        self.now = 0.0
        for line in ("1;1;CNTLON", "1;1;SRVON"):
            assert self.controller.handle(line, self.now).startswith("QoK")

    def move(self, label: str, joint: int, swing: float, params: MotionParams, *,
             probe_after: float | None = None) -> MoveRecord:
        """Fit polling, or with `probe_after`: one DSTATE that long after the start, then
        DSTATE until the RUN bit clears (a settle move)."""
        c = self.controller
        q0 = c.joints(self.now)
        target = q0.copy()
        target[joint] += swing
        for line in (f"1;1;EXECJOVRD {params.jovrd:g}", f"1;1;EXECACCEL {params.acc:g},{params.dec:g}",
                     "1;1;EXECJCAL=(" + ",".join(f"{v:.3f}" for v in target) + ")"):
            assert c.handle(line, self.now).startswith("QoK")
            self.now += 0.03
        started = self.now
        assert c.handle("1;1;EXECMOV JCAL", started) == "QoK"
        samples, running = [], []
        previous = None
        if probe_after is not None:
            self.now = started + probe_after
            running.append((self.now, c.moving(self.now)))
        while probe_after is None:  # JPOSF until the joints stand still
            self.now += JPOSF_S
            q = tuple(c.joints(self.now))
            samples.append((self.now, q))
            if previous == q:
                break
            previous = q
        while not running or running[-1][1]:  # DSTATE until the RUN bit clears
            self.now += DSTATE_S
            running.append((self.now, c.moving(self.now)))
        self.now += 0.05
        return MoveRecord(label, "joint", params, tuple(q0), tuple(c.joints(self.now)), started,
                          tuple(samples), tuple(running))


def fit_moves(polled: Polled, joints=range(6)) -> list[MoveRecord]:
    records = []
    for j in joints:
        out = MotionParams(jovrd=15, acc=100, dec=50)
        back = MotionParams(jovrd=15, acc=50, dec=100)
        records += [polled.move(f"J{j + 1}", j, 20.0, out), polled.move(f"J{j + 1} back", j, -20.0, back)]
    return records


def within(value: float, truth: float, tolerance: float) -> bool:
    return abs(value - truth) <= tolerance * abs(truth)


def test_speeds_and_ramps_come_back_exactly_and_settling_within_its_bounds():
    polled = Polled(HIDDEN)
    records = fit_moves(polled)
    fit = fit_timing(records, MotionTiming.nominal())
    assert fit.not_measured() == ()
    assert np.allclose(fit.timing.joint_speed, HIDDEN.joint_speed, rtol=1e-6)
    assert fit.timing.accel_s == pytest.approx(HIDDEN.accel_s, rel=1e-6)
    assert fit.timing.decel_s == pytest.approx(HIDDEN.decel_s, rel=1e-6)
    low, high = fit.settle_bounds
    assert low <= HIDDEN.settle_s <= high
    for record in records:
        interval = running_interval(record)
        assert interval is not None and interval[0] <= predicted_running_s(record, HIDDEN) <= interval[1]


def test_timed_probes_pin_the_settling_down():
    polled = Polled(HIDDEN)
    records = fit_moves(polled)
    first = fit_timing(records, MotionTiming.nominal())
    low, high = first.settle_bounds
    assert high - low > 0.02
    for k in range(8):  # each move asks DSTATE once, in the middle of what is still open
        q = polled.controller.joints(polled.now)
        swing = 10.0 * (-1) ** k
        planned = MoveRecord("p", "joint", MotionParams(jovrd=30), tuple(q), tuple(q + [swing, 0, 0, 0, 0, 0]), 0.0)
        profile_s = predicted_running_s(planned, first.timing) - first.timing.settle_s
        record = polled.move(f"settle {k}", 0, swing, MotionParams(jovrd=30), probe_after=profile_s + (low + high) / 2)
        records.append(record)
        low, high = settle_bounds(records, first.timing)
    assert high - low < 0.005
    assert fit_timing(records, MotionTiming.nominal()).timing.settle_s == pytest.approx(HIDDEN.settle_s, abs=0.003)


def test_a_joint_no_move_limited_keeps_its_value_and_says_so():
    polled = Polled(HIDDEN)
    fit = fit_timing(fit_moves(polled, joints=(0, 2)), MotionTiming.nominal())
    assert set(fit.not_measured()) == {"J2 speed", "J4 speed", "J5 speed", "J6 speed"}
    assert fit.timing.joint_speed[1] == 150.0 and fit.timing.joint_speed[3] == 240.0
    assert within(fit.timing.joint_speed[0], 141.0, 1e-6) and within(fit.timing.joint_speed[2], 170.0, 1e-6)


def test_a_sample_or_a_start_at_the_wrong_moment_is_left_out():
    polled = Polled(HIDDEN)
    records = fit_moves(polled)
    late = records[2]
    t, q = late.joints[3]
    records[2] = MoveRecord(late.label, late.kind, late.params, late.q_from, late.q_to, late.started_at,
                            (*late.joints[:3], (t - 0.04, q), *late.joints[4:]), late.running)
    shifted = records[5]  # its EXEC's answer came 30 ms late: it started then, or up to 30 ms later
    records[5] = MoveRecord(shifted.label, shifted.kind, shifted.params, shifted.q_from, shifted.q_to,
                            shifted.started_at - 0.03, shifted.joints, shifted.running, start_slack=0.03)
    fit = fit_timing(records, MotionTiming.nominal())
    assert np.allclose(fit.timing.joint_speed, HIDDEN.joint_speed, rtol=1e-6)
    assert within(fit.timing.accel_s, HIDDEN.accel_s, 1e-6) and within(fit.timing.decel_s, HIDDEN.decel_s, 1e-6)
    assert fit.moves == len(records) - 1
    assert fit.samples == sum(len(r.joints) for r in records) - len(shifted.joints) - 1
    low, high = fit.settle_bounds
    assert low <= HIDDEN.settle_s <= high  # its DSTATE answers still bound the settling, loosely
