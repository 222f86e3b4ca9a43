"""Who loads a timing overlay: the kinematics service's durations follow it, and `serve kin`
and `sim cr1` refuse a bad one before starting anything."""

from __future__ import annotations

import argparse

import pytest

from armhand.arm import sim_command
from armhand.kinematics.motion import MotionTiming, timed_arm
from armhand.kinematics.queries import KinematicsQueries
from armhand.kinservice import serve_command
from armhand.schemas import kin

SLOW = {"joint_speed": [75.0, 75.0, 90.0, 120.0, 90.0, 165.0], "accel_s": 0.4, "settle_s": 0.1}


def test_the_kinematics_service_times_moves_with_the_arms_timing():
    request = kin.ArmDurationRequest(from_q=[0, 30, 100, 0, 45, 0], op="mov", target=[300, 0, 400, 180, 0, 180])
    nominal = KinematicsQueries().arm_duration(request).seconds
    slow = KinematicsQueries(timed_arm(MotionTiming.nominal().with_values(SLOW))).arm_duration(request).seconds
    assert slow > 1.5 * nominal


def _args(module, argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    args = parser.parse_args(argv)
    args.config = None
    return args


@pytest.mark.parametrize("module", [serve_command, sim_command])
def test_a_bad_overlay_stops_the_command_before_it_starts(module, tmp_path, capsys):
    bad = tmp_path / "timing.toml"
    bad.write_text("[timing]\naccel = 0.3\n")
    assert module.run(_args(module, ["--timing", str(bad)])) == 2
    assert f"{bad}: unknown timing key(s) ['accel']" in capsys.readouterr().err
