"""The motion-time model against hand-computed cases."""

import math

import numpy as np
import pytest

from armhand.kinematics import (
    RV2A,
    MotionParams,
    OutOfRangeError,
    TrapezoidProfile,
    UnreachableError,
    duration,
    matrix_to_xyzabc,
    plan_arc,
    plan_mov,
    plan_mvs,
    track_joints,
    xyzabc_to_matrix,
)
from armhand.kinematics.motion import MAX_JUMP_DEG, path_times

HOME = np.array([0.0, 0.0, 90.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def arm():
    return RV2A()


# -- profile ----------------------------------------------------------------------------


def test_trapezoid_long_move():
    p = TrapezoidProfile(distance=100.0, speed=50.0, t_acc=0.2, t_dec=0.4)
    assert p.duration == pytest.approx(2.0 + 0.3)
    assert p.position(0.0) == 0.0 and p.position(p.duration) == 100.0
    assert p.position(0.2) == pytest.approx(0.5 * 50 * 0.2)  # end of the ramp: 5 mm
    assert p.velocity(1.0) == pytest.approx(50.0)
    t = np.linspace(-1, 3, 2001)
    x = p.position(t)
    assert np.all(np.diff(x) >= -1e-12) and x[0] == 0 and x[-1] == 100.0
    # Position is the integral of velocity.
    assert np.trapezoid(p.velocity(t), t) == pytest.approx(100.0, rel=1e-4)


def test_trapezoid_becomes_triangle_for_short_moves():
    # 10 mm at 150 mm/s with 0.2 s ramps: accel 750 mm/s^2; a triangle of two 0.11547 s halves.
    p = TrapezoidProfile(distance=10.0, speed=150.0, t_acc=0.2, t_dec=0.2)
    assert p.duration == pytest.approx(2 * math.sqrt(10.0 / 750.0))
    assert p.peak_speed == pytest.approx(750.0 * math.sqrt(10.0 / 750.0))
    assert p.cruise == 0.0
    assert p.position(p.duration / 2) == pytest.approx(5.0)


def test_zero_move():
    p = TrapezoidProfile(0.0, 1.0, 0.2, 0.2)
    assert p.duration == 0.0 and p.position(1.0) == 0.0


# -- MOV --------------------------------------------------------------------------------


def test_mov_single_joint_at_max_speed(arm):
    m = plan_mov([0, 0, 90, 0, 0, 0], [150, 0, 90, 0, 0, 0], MotionParams(), arm)
    assert m.duration == pytest.approx(1.0 + 0.2)  # 150 deg at 150 deg/s, plus (0.2 + 0.2) / 2


@pytest.mark.parametrize(
    "params, expected",
    [
        (MotionParams(ovrd=50), 2.0 + 0.2),
        (MotionParams(jovrd=50, ovrd=50), 4.0 + 0.2),
        (MotionParams(acc=400, dec=50), 1.0 + (0.05 + 0.4) / 2),
        (MotionParams(spd=10), 1.0 + 0.2),  # SPD does not affect joint moves
    ],
)
def test_mov_overrides_and_accel(arm, params, expected):
    assert plan_mov([0, 0, 90, 0, 0, 0], [150, 0, 90, 0, 0, 0], params, arm).duration == pytest.approx(expected)


def test_mov_slowest_joint_sets_time_and_all_move_together(arm):
    q0 = np.array([0.0, 0.0, 90.0, 0.0, 0.0, -165.0])
    q1 = np.array([30.0, 0.0, 90.0, 0.0, 0.0, 165.0])  # J1 30 deg (0.2 s), J6 330 deg (1 s)
    m = plan_mov(q0, q1, MotionParams(), arm)
    assert m.duration == pytest.approx(1.2)
    assert np.allclose(m.sample(0.6), [15.0, 0, 90, 0, 0, 0.0])
    samples = m.sample(np.array([0.0, 0.3, 1.2, 5.0]))
    assert samples.shape == (4, 6)
    assert np.allclose(samples[0], q0) and np.allclose(samples[2:], q1)
    # Fractions of the way are the same for every moving joint.
    frac = (samples[1] - q0)[[0, 5]] / (q1 - q0)[[0, 5]]
    assert frac[0] == pytest.approx(frac[1])


def test_mov_short_move_is_a_triangle(arm):
    m = plan_mov(HOME, HOME + [10, 0, 0, 0, 0, 0], MotionParams(), arm)
    assert m.duration == pytest.approx(2 * math.sqrt(10.0 / 750.0))


# -- MVS --------------------------------------------------------------------------------


def test_mvs_straight_line_at_spd_times_ovrd():
    A = xyzabc_to_matrix([400, -250, 300, 180, 0, 180])
    B = xyzabc_to_matrix([400, 250, 300, 180, 0, 180])
    m = plan_mvs(A, B, MotionParams(spd=1000, ovrd=50))
    assert m.duration == pytest.approx(500.0 / 500.0 + 0.2)
    mid = m.sample(m.duration / 2)
    assert np.allclose(mid[:3, 3], [400, 0, 300]) and np.allclose(mid[:3, :3], A[:3, :3])
    path = m.sample(np.linspace(0, m.duration, 50))
    assert np.allclose(path[:, 0, 3], 400) and np.allclose(path[:, 2, 3], 300)


def test_mvs_spd_capped_by_the_arm(arm):
    A = xyzabc_to_matrix([400, -350, 300, 180, 0, 180])
    B = xyzabc_to_matrix([400, 350, 300, 180, 0, 180])
    assert plan_mvs(A, B, MotionParams(spd=9000), arm).duration == pytest.approx(700 / 3500 + 0.2)


def test_mvs_orientation_is_slerped_and_rotation_timed():
    A = xyzabc_to_matrix([400, 0, 300, 180, 0, 0])
    B = xyzabc_to_matrix([400, 0, 300, 180, 0, 90])  # 90 deg about the world z, no translation
    m = plan_mvs(A, B, MotionParams(rot_spd=180))
    assert m.duration == pytest.approx(0.5 + 0.2)
    halfway = m.sample_xyzabc(m.duration / 2)
    assert np.allclose(halfway, [400, 0, 300, 180, 0, 45], atol=1e-9)


# -- arcs -------------------------------------------------------------------------------


def _pose(x, y, z):
    return xyzabc_to_matrix([x, y, z, 180, 0, 180])


P1, P2, P3 = _pose(400, 0, 300), _pose(500, 100, 300), _pose(600, 0, 300)  # centre (500, 0, 300)
CENTRE = np.array([500.0, 0, 300])
SLOW = MotionParams(spd=100)


def _radius(path):
    return np.linalg.norm(path[:, :3, 3] - CENTRE, axis=1)


def test_mvr_half_circle_through_p2():
    m = plan_arc("mvr", P1, P1, P2, P3, SLOW)
    assert len(m.motions) == 1
    assert m.duration == pytest.approx(math.pi + 0.2)
    path = m.sample(np.linspace(0, m.duration, 201))
    assert np.allclose(_radius(path), 100.0)
    assert np.min(np.linalg.norm(path[:, :3, 3] - P2[:3, 3], axis=1)) < 1.0
    assert np.allclose(path[-1], P3)


def test_mvr2_takes_the_other_side():
    m = plan_arc("mvr2", P1, P1, P2, P3, SLOW)
    assert m.duration == pytest.approx(math.pi + 0.2)
    path = m.sample(np.linspace(0, m.duration, 201))
    assert np.allclose(_radius(path), 100.0)
    assert np.all(path[:, 1, 3] <= 1e-9)  # y <= 0: the half without P2
    assert np.allclose(m.sample(m.duration / 2)[:3, 3], [500, -100, 300])


def test_mvr3_centre_is_p2():
    m = plan_arc("mvr3", P1, P1, _pose(500, 0, 300), _pose(500, 100, 300), SLOW)
    assert m.duration == pytest.approx(math.pi / 2 + 0.2)  # a quarter circle of radius 100
    with pytest.raises(ValueError):
        plan_arc("mvr3", P1, P1, _pose(500, 0, 300), _pose(500, 150, 300), SLOW)


def test_mvc_full_circle_back_to_p1():
    m = plan_arc("mvc", P1, P1, P2, P3, SLOW)
    assert m.duration == pytest.approx(2 * math.pi + 0.2)
    assert np.allclose(m.sample(m.duration), P1)
    path = m.sample(np.linspace(0, m.duration, 401))
    assert np.allclose(_radius(path), 100.0)


def test_arc_from_elsewhere_first_moves_straight_to_p1():
    start = _pose(400, 0, 400)  # 100 mm above P1
    m = plan_arc("mvr", start, P1, P2, P3, SLOW)
    assert len(m.motions) == 2
    assert m.duration == pytest.approx((1.0 + 0.2) + (math.pi + 0.2))
    assert np.allclose(m.sample(1.2), P1)
    assert np.allclose(m.sample(0.6)[:3, 3], [400, 0, 350])


def test_arc_orientation_passes_the_given_poses():
    B = xyzabc_to_matrix([500, 100, 300, 180, 0, 90])
    m = plan_arc("mvr", P1, P1, B, P3, SLOW)
    path = m.sample(np.linspace(0, m.duration, 2001))
    k = np.argmin(np.linalg.norm(path[:, :3, 3] - B[:3, 3], axis=1))
    assert np.allclose(path[k, :3, :3], B[:3, :3], atol=1e-2)


def test_collinear_arc_points_are_refused():
    with pytest.raises(ValueError):
        plan_arc("mvr", P1, P1, _pose(500, 0, 300), P3, SLOW)
    with pytest.raises(ValueError):
        plan_arc("spiral", P1, P1, P2, P3, SLOW)


# -- joints along Cartesian moves ---------------------------------------------------------


def test_track_joints_reachable_line(arm):
    q0 = np.array([0.0, 20.0, 100.0, 0.0, 60.0, 0.0])
    T0, flag = arm.fk(q0)
    T1 = T0.copy()
    T1[1, 3] += 100.0
    m = plan_mvs(T0, T1, MotionParams(spd=200), arm)
    t = np.linspace(0, m.duration, 50)
    track = track_joints(m, t, q0, arm)
    assert track.first_invalid is None and track.valid.all() and track.flag == flag
    assert np.allclose(track.q[0], q0, atol=1e-9)
    T_track, flags = arm.fk(track.q)
    assert np.allclose(T_track, m.sample(t), atol=1e-8) and np.all(flags == flag)


def test_track_joints_stops_where_the_path_leaves_the_workspace(arm):
    q0 = np.array([0.0, 20.0, 100.0, 0.0, 60.0, 0.0])
    T0, _ = arm.fk(q0)
    T1 = T0.copy()
    T1[0, 3] += 1000.0  # far out of reach
    m = plan_mvs(T0, T1, MotionParams(spd=500), arm)
    track = track_joints(m, np.linspace(0, m.duration, 200), q0, arm)
    assert track.first_invalid is not None and 0 < track.first_invalid < 199
    assert np.isnan(track.q[track.first_invalid:]).all() and track.valid[: track.first_invalid].all()
    assert 0 < track.first_invalid_time < m.duration


def test_track_joints_finds_the_first_wrist_flip_as_the_step_rule_does(arm):
    """first_jump: the first sample a joint reaches by more than MAX_JUMP_DEG from the one
    before (from q_start for the first step), checked against that rule in numpy on lines
    from poses near and away from the wrist singularity."""
    rng = np.random.default_rng(11)
    flips = 0
    for i in range(300):
        q0 = rng.uniform(arm.lower * 0.8, arm.upper * 0.8)
        if i % 3 == 0:
            q0[4] = rng.uniform(-3, 3)  # J5 near 0
        T0, _ = arm.fk(q0)
        target = matrix_to_xyzabc(T0) + np.concatenate([rng.normal(0, 60, 3), rng.normal(0, 20, 3)])
        m = plan_mvs(T0, xyzabc_to_matrix(target), MotionParams(spd=200), arm)
        t = path_times(m.duration, 5000)
        track = track_joints(m, t, q0, arm)
        if track.first_invalid is not None:
            continue
        joints = track.q.copy()
        joints[0] = q0
        steps = np.max(np.abs(np.diff(joints, axis=0)), axis=1)
        expected = int(np.argmax(steps > MAX_JUMP_DEG)) + 1 if np.any(steps > MAX_JUMP_DEG) else None
        assert track.first_jump == expected
        flips += expected is not None
    assert flips > 0  # the sample did include wrist flips
    assert len(path_times(1.0, 5000)) == 251 and len(path_times(100.0, 5000)) == 5000


def test_track_joints_continues_j6_beyond_180(arm):
    q0 = np.array([0.0, 20.0, 100.0, 0.0, 60.0, 170.0])
    T0, _ = arm.fk(q0)
    spin = np.eye(4)
    c, s = math.cos(math.radians(25)), math.sin(math.radians(25))
    spin[:2, :2] = [[c, -s], [s, c]]  # about the tool's z = the J6 axis
    m = plan_mvs(T0, T0 @ spin, MotionParams(), arm)
    track = track_joints(m, np.linspace(0, m.duration, 30), q0, arm)
    assert track.valid.all() and track.q[-1, 5] == pytest.approx(195.0)
    m = plan_mvs(T0, T0 @ spin @ spin, MotionParams(), arm)  # to 220: past the 200 limit
    track = track_joints(m, np.linspace(0, m.duration, 30), q0, arm)
    assert track.first_invalid is not None and track.valid[0]


# -- duration() -------------------------------------------------------------------------


def test_duration_ops(arm):
    q0 = np.array([0.0, 20.0, 100.0, 0.0, 60.0, 0.0])
    q1 = np.array([100.0, 20.0, 100.0, 0.0, 60.0, 0.0])
    T1, _ = arm.fk(q1)
    assert duration("mvj", q0, q1, MotionParams(), arm) == pytest.approx(100 / 150 + 0.2)
    assert duration("mov", q0, T1, MotionParams(), arm) == pytest.approx(100 / 150 + 0.2)
    T0, _ = arm.fk(q0)
    T2 = T0.copy()
    T2[2, 3] -= 100.0
    assert duration("mvs", q0, T2, MotionParams(spd=200), arm) == pytest.approx(0.5 + 0.2)
    arc = [T0, T0 @ xyzabc_to_matrix([50, 50, 0, 0, 0, 0]), T0 @ xyzabc_to_matrix([100, 0, 0, 0, 0, 0])]
    assert duration("mvr", q0, arc, MotionParams(spd=50 * math.pi), arm) == pytest.approx(1.0 + 0.2)


def test_duration_refusals(arm):
    q0 = np.array([0.0, 20.0, 100.0, 0.0, 60.0, 0.0])
    with pytest.raises(UnreachableError):
        duration("mov", q0, [3000, 0, 0, 0, 0, 0], MotionParams(), arm)
    with pytest.raises(UnreachableError):
        duration("mvs", q0, [3000, 0, 0, 0, 0, 0], MotionParams(), arm)
    with pytest.raises(OutOfRangeError):
        duration("mvj", q0, [0, 0, 0, 0, 0, 0], MotionParams(), arm)  # q3 = 0 < 50
    with pytest.raises(OutOfRangeError):
        duration("mov", [0, 0, 0, 0, 0, 0], [400, 0, 400, 180, 0, 180], MotionParams(), arm)
    with pytest.raises(ValueError):
        duration("jump", q0, q0, MotionParams(), arm)


@pytest.mark.parametrize("kwargs", [{"ovrd": 0}, {"jovrd": 101}, {"acc": 401}, {"dec": 0.5}, {"spd": 0}])
def test_motion_params_validation(kwargs):
    with pytest.raises(ValueError):
        MotionParams(**kwargs)


def test_motion_params_accel_times():
    p = MotionParams(acc=400, dec=50)
    assert p.t_acc == pytest.approx(0.05) and p.t_dec == pytest.approx(0.4)
