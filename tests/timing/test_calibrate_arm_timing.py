"""`armhand calibrate arm-timing` against the CR1 simulator on a real pty, the simulated arm
given a timing the tool is not told: the fit recovers it within 5 %, predictions on fresh
moves improve accordingly, and the tool refuses to move when it should (nothing sent).

The fit and one usage error run the tool as a process; the other refusals run its `main` in
this process (tests/fixtures/cli_in_process.py): same code and output, without an
interpreter start and the kinematics imports per run."""

from __future__ import annotations

import asyncio
import json
import os
import sys

import numpy as np
import pytest

from armhand.arm.simulator import CR1Simulator
from armhand.kinematics import MotionParams, plan_mov, plan_mvs
from armhand.kinematics.motion import MotionTiming, load_timing, timed_arm
from armhand.runtime.serial_link import SerialLink
from tests.arm.cr1_session import CR1_LINE, READY_Q
from tests.fixtures.cli_in_process import run_cli

ENTRY_POINT = [sys.executable, "-m", "armhand.client.cli.main", "calibrate", "arm-timing"]
HIDDEN = {"joint_speed": [162.0, 141.0, 196.0, 215.0, 170.0, 350.0], "accel_s": 0.17, "decel_s": 0.24,
          "settle_s": 0.08}
QUICK = ["--cruise-s", "0.6", "--amplitude", "15"]
MOVES = ("EXECMOV", "EXECMVS", "EXECMVR", "EXECMVC")


async def power_on(simulator: CR1Simulator, *lines: str) -> None:
    link = await SerialLink.open(simulator.path, CR1_LINE)
    try:
        for line in lines:
            link.write(line.encode() + b"\r")
            assert (await link.read_until(b"\r", timeout=3.0)).startswith(b"QoK")
    finally:
        await link.close()


async def calibrate(*args: str, stdin: int | None = asyncio.subprocess.DEVNULL) -> tuple[int, str, str]:
    process = await asyncio.create_subprocess_exec(*ENTRY_POINT, *args, stdin=stdin, stdout=asyncio.subprocess.PIPE,
                                                   stderr=asyncio.subprocess.PIPE)
    out, err = await process.communicate()
    assert process.returncode is not None
    return process.returncode, out.decode(), err.decode()


async def calibrate_here(*args: str) -> tuple[int, str, str]:
    """The same command run in this process (its stdin empty and not a terminal)."""
    result = await run_cli("calibrate", "arm-timing", *args)
    return result.returncode, result.stdout, result.stderr


def moves_sent(simulator: CR1Simulator) -> list[str]:
    return [line for line, _ in simulator.controller.history if any(word in line for word in MOVES)]


def fresh_moves(arm) -> list[float]:
    """Running times of moves unlike the calibration's, as the model of `arm` predicts them."""
    q0 = np.array(READY_Q)
    T0, _ = arm.fk(q0)
    T1 = T0.copy()
    T1[:3, 3] += [40.0, -30.0, 25.0]
    return [
        plan_mov(q0, q0 + [35, -10, 15, 0, 0, 0], MotionParams(jovrd=40, acc=70, dec=140), robot=arm).duration,
        plan_mov(q0, q0 + [0, 0, 0, 60, -25, 90], MotionParams(jovrd=25, ovrd=80), robot=arm).duration,
        plan_mov(q0, q0 + [-5, 20, -20, 10, 10, 10], MotionParams(jovrd=60, acc=200, dec=60), robot=arm).duration,
        plan_mvs(T0, T1, MotionParams(spd=90, acc=120, dec=90), robot=arm).duration,
    ]


@pytest.mark.long  # tens of seconds alone: started early (tests/conftest.py)
async def test_the_fit_recovers_the_simulators_hidden_timing(tmp_path):
    hidden = MotionTiming.nominal().with_values(HIDDEN)
    out = tmp_path / "arm-timing.toml"
    async with CR1Simulator(robot=timed_arm(hidden), initial_q=READY_Q) as simulator:
        await power_on(simulator, "1;1;CNTLON", "1;1;SRVON")
        code, stdout, stderr = await calibrate("--port", simulator.path, "--yes", "--json", "--out", str(out), *QUICK)
        assert code == 0, stderr
        final = simulator.snapshot()
    assert np.allclose(final.q, READY_Q, atol=0.01)  # back where it started
    assert (final.params.spd, final.params.jovrd, final.params.acc, final.params.dec) == (3500, 100, 100, 100)
    fitted = load_timing(out)
    for name, truth, value in zip(
        ("J1", "J2", "J3", "J4", "J5", "J6", "accel_s", "decel_s", "settle_s"),
        [*hidden.joint_speed, hidden.accel_s, hidden.decel_s, hidden.settle_s],
        [*fitted.joint_speed, fitted.accel_s, fitted.decel_s, fitted.settle_s], strict=True,
    ):
        assert abs(value - truth) <= 0.05 * truth, f"{name}: fitted {value:.4g}, hidden {truth:.4g}\n{stdout}\n{stderr}"
    report = json.loads(stdout)
    assert report["not_measured"] == [] and report["file"] == str(out)
    # The tool's own before/after on its check moves (running time by DSTATE, +-50 ms) ...
    assert report["mean_abs_error_s"]["after"] < report["mean_abs_error_s"]["before"]
    # ... and exactly, on fresh moves: the fitted model predicts the hidden arm's times.
    truth = np.array(fresh_moves(timed_arm(hidden)))
    before = np.abs(np.array(fresh_moves(timed_arm(MotionTiming.nominal()))) - truth) / truth
    after = np.abs(np.array(fresh_moves(timed_arm(fitted))) - truth) / truth
    assert after.max() < 0.02 and after.mean() < before.mean() / 4, (before, after)


async def test_it_refuses_to_move_without_cntl_and_servo_or_confirmation(tmp_path):
    async with CR1Simulator(initial_q=READY_Q) as simulator:
        code, _, stderr = await calibrate_here("--port", simulator.path, "--yes", "--out", str(tmp_path / "t.toml"))
        assert code == 1 and "operation right (CNTL) and the servo are off" in stderr
        await power_on(simulator, "1;1;CNTLON")
        code, _, stderr = await calibrate_here("--port", simulator.path, "--yes", "--out", str(tmp_path / "t.toml"))
        assert code == 1 and "the servo is off" in stderr and "armhand arm servo on" in stderr
        await power_on(simulator, "1;1;SRVON")
        code, _, stderr = await calibrate_here("--port", simulator.path, "--out", str(tmp_path / "t.toml"))
        assert code == 1 and "pass --yes" in stderr
        code, stdout, _ = await calibrate_here("--port", simulator.path, "--dry-run")
        assert code == 0 and "fit    MVJ  J1 +20 deg" in stdout and "check  MVS" in stdout
        assert moves_sent(simulator) == [] and not (tmp_path / "t.toml").exists()


async def test_it_refuses_while_another_process_holds_the_port(tmp_path):
    async with CR1Simulator(initial_q=READY_Q) as simulator:
        await power_on(simulator, "1;1;CNTLON", "1;1;SRVON")
        holder = await asyncio.create_subprocess_exec(
            sys.executable, "-c",
            f"import os, sys; fd = os.open({simulator.path!r}, os.O_RDWR | os.O_NOCTTY); print('open', flush=True); "
            "sys.stdin.read()",
            stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE)
        try:
            assert holder.stdout is not None and await holder.stdout.readline() == b"open\n"
            code, _, stderr = await calibrate_here("--port", simulator.path, "--yes")
        finally:
            assert holder.stdin is not None
            holder.stdin.close()
            await holder.wait()
        assert code == 1 and f"pid {holder.pid}" in stderr and "stop the arm server" in stderr
        assert moves_sent(simulator) == []


@pytest.mark.parametrize(("args", "says"), [
    (["--amplitude", "0"], "--amplitude must be in (0, 90]"),
    (["--timing", "/nonexistent/timing.toml"], "No such file"),
    ([], "give --port"),
])
async def test_bad_arguments_exit_2(args, says):
    port = [] if not args else ["--port", os.devnull]
    code, _, stderr = await calibrate_here(*port, *args)
    assert code == 2 and says in stderr


async def test_the_command_as_a_process_exits_2_on_a_bad_argument():
    code, _, stderr = await calibrate("--port", os.devnull, "--amplitude", "0")
    assert code == 2 and "--amplitude must be in (0, 90]" in stderr
