"""`armhand hand calibrate` in a real terminal (a pty the test types into), against the hand
server on a simulated SSC-32 just powered up, whose servos follow a calibration the tool is
not told: the test plays the user who sees the fingers, and the written file must give the
hidden calibration back."""

from __future__ import annotations

import pytest

from armhand.client.lease import lease
from armhand.hand.calibration_file import default_calibration, load_calibration
from tests.bringup.hand_setup import powered_up_hand, tool_flags, write_hidden_calibration
from tests.bringup.hand_user import HandUser
from tests.bringup.pty_terminal import CLI, PtyTerminal


@pytest.mark.timeout(300)
async def test_calibration_recovers_the_hidden_calibration(tmp_path, zenoh_endpoint):
    hidden = write_hidden_calibration(tmp_path / "hidden.toml")
    out = tmp_path / "calibrated.toml"
    base = default_calibration()
    argv = [*CLI, "hand", "calibrate", "--out", str(out), "--jog-rate", "20000", *tool_flags(zenoh_endpoint)]
    async with powered_up_hand(tmp_path, zenoh_endpoint, hidden) as (sim, moves, _client):
        async with PtyTerminal(argv) as term:
            user = HandUser(term, sim, hidden)
            for number, joint in enumerate(base.joints, start=1):
                await user.calibrate(joint, number, len(base.joints))
            assert await term.exit_code() == 0, term.tail()
            assert f"wrote {out}: 16 servo(s) calibrated" in term.screen
        # Every servo was first positioned without a time (it had no known position).
        assert moves.first_moves() == dict.fromkeys(base.channels, 0)

    written = load_calibration(out)
    assert written.channel_map == base.channel_map and dict(written.servos) == dict(base.servos)
    for joint in written.joints:
        truth = hidden.joint(joint.finger, joint.joint)
        lo, hi = truth.usable_deg
        # The marks are whole microseconds, some only 20-30 deg apart (the servo reaches no
        # further): the line comes back within a few microseconds, a fraction of a degree.
        assert abs(joint.pulse_at_0_us - truth.pulse_at_0_us) <= 4, joint.id
        assert abs(joint.pulse_at_90_us - truth.pulse_at_90_us) <= 4, joint.id
        for angle in (lo, (lo + hi) / 2, hi):
            assert abs(joint.pulse_to_angle(truth.angle_to_pulse(angle)) - angle) < 0.5, (joint.id, angle)
    text = out.read_text()
    assert "# NOTE: the lab's calibration table put the thumb's q4 on channel 18." in text  # comments kept
    assert text.count("# calibrated ") == 16


@pytest.mark.timeout(120)
async def test_calibrate_refuses_without_the_lease_and_moves_nothing(tmp_path, zenoh_endpoint):
    hidden = write_hidden_calibration(tmp_path / "hidden.toml")
    argv = [*CLI, "hand", "calibrate", "--out", str(tmp_path / "out.toml"), *tool_flags(zenoh_endpoint)]
    async with powered_up_hand(tmp_path, zenoh_endpoint, hidden) as (_sim, moves, client):
        async with lease(client, "operator-1", devices=("hand",)), PtyTerminal(argv) as term:
            await term.expect(r"refused: .*leased to 'operator-1'.*run it again")
            assert await term.exit_code() == 3  # not allowed: another holds the lease
        assert moves.first_moves() == {}
    assert not (tmp_path / "out.toml").exists()


@pytest.mark.timeout(120)
async def test_ctrl_c_ends_the_calibration_writes_nothing_and_frees_the_lease(tmp_path, zenoh_endpoint):
    hidden = write_hidden_calibration(tmp_path / "hidden.toml")
    argv = [*CLI, "hand", "calibrate", "--out", str(tmp_path / "out.toml"), *tool_flags(zenoh_endpoint)]
    async with powered_up_hand(tmp_path, zenoh_endpoint, hidden) as (_sim, _moves, client):
        async with PtyTerminal(argv) as term:
            await term.expect(r"\[ch 15\] pulse (\d+) us")
            term.type("\x03")
            assert await term.exit_code() == 130
            assert "interrupted: nothing written" in term.screen
        async with lease(client, "next-user", devices=("hand",)):  # not left held
            pass
    assert not (tmp_path / "out.toml").exists()
