"""The hand server against the SSC-32 simulator over a real pty, through real Zenoh."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from armhand.client import Refused
from armhand.hand.calibration_file import default_calibration
from tests.fixtures.hand_cell import hand_cell

pytestmark = pytest.mark.timeout(60)

CAL = default_calibration()
NAN = math.nan


def full_hand_pose() -> np.ndarray:
    """Every actuated joint somewhere inside its usable range."""
    lo, hi = CAL.usable_lo, CAL.usable_hi
    q = lo + 0.3 * (hi - lo)
    q[0, :4] = 0.0
    return q


async def test_full_hand_move_ends_with_every_channel_at_its_calibrated_pulse(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        q = full_hand_pose()
        reply = await cell.client.hand.move(q, ms=300)
        assert reply["ok"] and reply["ms"] == 300 and reply["clamped"] == []
        assert len(cell.move_lines()) == 1  # one group move on the wire
        await cell.client.hand.wait_stop(timeout_s=5)
        expected = CAL.check_joints(q).pulses
        assert len(expected) == 16
        assert cell.sim.pulses() == pytest.approx(expected, abs=0.5)
        await asyncio.sleep(0.1)
        state = await cell.client.hand.get_state()
        assert state["connected"] and not state["moving"]
        np.testing.assert_allclose(np.array(state["q"]), q, atol=0.6)  # pulses are whole microseconds


async def test_nan_joints_are_left_where_they_are(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        before = cell.sim.pulses()
        q = np.full((4, 5), NAN)
        q[1, 1] = 45.0  # middle finger q2 only
        await cell.client.hand.move(q, ms=100)
        await cell.client.hand.wait_stop(timeout_s=5)
        after = cell.sim.pulses()
        moved = CAL.channel_of(2, 2)
        assert after[moved] == CAL.check_joints(q).pulses[moved]
        assert {ch: p for ch, p in after.items() if ch != moved} == {ch: p for ch, p in before.items() if ch != moved}
        assert cell.move_lines()[-1].count(b"#") == 1


async def test_refused_moves_send_no_byte_and_name_the_joint(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        q = np.full((4, 5), NAN)
        q[1, 0] = 90.0  # index q2 at 90 deg needs 300 us
        with pytest.raises(Refused) as error:
            await cell.client.hand.move(q, ms=100)
        assert error.value.code == "out_of_range"
        assert (
            "finger 1 (index) q2" in error.value.message
            and "90" in error.value.message
            and "usable" in error.value.message
        )

        q = np.full((4, 5), NAN)
        q[0, 2] = 10.0  # ring finger has no q1
        with pytest.raises(Refused) as error:
            await cell.client.hand.move(q)
        assert error.value.code == "out_of_range" and "q1" in error.value.message

        with pytest.raises(Refused) as error:
            await cell.client.hand.command("move", q=[[0.0] * 5] * 3)
        assert error.value.code == "bad_request"

        with pytest.raises(Refused) as error:
            await cell.client.hand.move_pulses({3: 1500})
        assert error.value.code == "out_of_range" and "not wired" in error.value.message

        with pytest.raises(Refused) as error:
            await cell.client.hand.move_pulses({31: 2400})  # thumb q1 is an HS-225BB: 900..2100
        assert error.value.code == "out_of_range" and "900..2100" in error.value.message
        await asyncio.sleep(0.1)
        assert cell.move_lines() == []


async def test_clamp_moves_to_the_range_end_and_reports_it(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        q = np.full((4, 5), NAN)
        q[1, 3] = 0.0  # little finger q2 at 0 deg needs 2800 us
        reply = await cell.client.hand.move(q, ms=100, clamp=True)
        (clamped,) = reply.clamped
        lo, _ = CAL.usable_range(4, 2)
        assert (clamped.finger, clamped.joint, clamped.asked) == (4, 2, 0.0)
        assert clamped.used == pytest.approx(lo)
        await cell.client.hand.wait_stop(timeout_s=5)
        assert cell.sim.pulse(CAL.channel_of(4, 2)) == pytest.approx(CAL.joint(4, 2).angle_to_pulse(lo), abs=1)


async def test_busy_now_wait_and_stop_mid_move(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        q = np.full((4, 5), NAN)
        q[1, 1] = 80.0
        await hand.move(q, ms=2000)
        with pytest.raises(Refused) as error:
            await hand.move(q, ms=100)
        assert error.value.code == "busy" and "'now'" in error.value.message
        assert len(cell.move_lines()) == 1

        await asyncio.sleep(0.3)
        await hand.stop()
        await asyncio.sleep(0.3)
        held = cell.sim.pulse(CAL.channel_of(2, 2))
        assert not cell.sim.moving
        start, target = 1500, CAL.check_joints(q).pulses[CAL.channel_of(2, 2)]
        assert min(start, target) < held < max(start, target)  # stopped part way

        await hand.move(q, ms=800)
        q2 = q.copy()
        q2[1, 1] = 10.0
        await hand.move(q2, ms=200, mode="now")  # pre-empts: the SSC-32 starts from where it is
        await hand.wait_stop(timeout_s=5)
        assert cell.sim.pulse(CAL.channel_of(2, 2)) == CAL.check_joints(q2).pulses[CAL.channel_of(2, 2)]

        await hand.move(q, ms=400)
        await hand.move(q2, ms=100, mode="wait")  # sent only once the first has finished
        assert cell.sim.model.last_move_duration_s == pytest.approx(0.1, abs=0.02)
        await hand.wait_stop(timeout_s=5)


async def test_state_is_published_and_limits_answered(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        states: asyncio.Queue = asyncio.Queue()
        cell.client.node.subscribe(cell.client.node.keys.hand_state, lambda k, p: states.put_nowait(p))
        from armhand.schemas import decode_plain

        first = decode_plain(await asyncio.wait_for(states.get(), 5))
        assert first["connected"] and set(first["pw"]) == {str(c) for c in CAL.channels}
        assert np.array(first["q"]).shape == (4, 5)
        limits = await cell.client.hand.limits()
        np.testing.assert_allclose(limits["lo"], CAL.usable_lo)
        np.testing.assert_allclose(limits["hi"], CAL.usable_hi)


async def test_unplug_reports_disconnected_refuses_and_reconnects(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.sim.stop()  # the cable is pulled
        async with asyncio.timeout(5):
            while cell.server.link.connected:
                await asyncio.sleep(0.02)
        state = await cell.client.hand.get_state()
        assert state["connected"] is False
        q = np.full((4, 5), NAN)
        q[1, 1] = 30.0
        with pytest.raises(Refused) as error:
            await cell.client.hand.move(q)
        assert error.value.code == "not_ready"

        await cell.sim.start()  # plugged back in (a new pty behind the same link path)
        await cell.wait_connected(timeout=10)
        await cell.client.hand.move(q, ms=100)
        await cell.client.hand.wait_stop(timeout_s=5)
        assert cell.sim.pulse(CAL.channel_of(2, 2)) == CAL.check_joints(q).pulses[CAL.channel_of(2, 2)]


async def test_client_state_and_subscribe(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        events: list[dict] = []
        cell.client.hand.subscribe(events.append, events=True)
        state = await cell.client.hand.state()
        assert state["connected"] and len(state["q"]) == 4
        q = np.full((4, 5), NAN)
        q[2, 4] = 40.0
        await cell.client.hand.move(q, ms=150)
        await cell.client.hand.wait_stop(timeout_s=5)
        await asyncio.sleep(0.3)
        kinds = [e["kind"] for e in events]
        assert "started" in kinds and "done" in kinds
        seqs = [e["seq"] for e in events]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
        latest = await cell.client.hand.state()
        assert latest["q"][2][4] == pytest.approx(40.0, abs=0.6)


async def test_cli_movehand_from_20_numbers_and_a_file(tmp_path, zenoh_endpoint):
    import subprocess
    import sys

    flags = ["--prefix", "armhand-test", "--connect", zenoh_endpoint, "--no-multicast-scouting"]
    cli = [sys.executable, "-m", "armhand.client.cli.main", "hand"]

    def call(*args):
        return subprocess.run([*cli, *args, *flags], capture_output=True, text=True, timeout=60)

    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        loop = asyncio.get_running_loop()
        numbers = [
            "nan", "nan", "nan", "nan", "nan",
            "nan", "45", "nan", "nan", "nan",
            "nan", "nan", "nan", "nan", "nan",
            "nan", "nan", "nan", "nan", "nan",
        ]
        result = await loop.run_in_executor(None, lambda: call("move", *numbers, "--ms", "100"))
        assert result.returncode == 0, result.stderr
        assert "accepted: 100 ms" in result.stdout
        await cell.client.hand.wait_stop(timeout_s=5)
        channel = CAL.channel_of(2, 2)
        assert cell.sim.pulse(channel) == CAL.joint(2, 2).angle_to_pulse(45.0)

        grasp = tmp_path / "grasp.toml"
        grasp.write_text(
            "q = [[0, 0, 0, 0, 0], [90, 90, 90, 90, 0], [nan, nan, nan, nan, nan], [nan, nan, nan, nan, nan]]\n"
        )
        refused = await loop.run_in_executor(None, lambda: call("move", str(grasp)))
        assert (
            refused.returncode == 1
            and "refused (out_of_range)" in refused.stderr
            and "finger 1 (index) q2" in refused.stderr
        )
        clamped = await loop.run_in_executor(None, lambda: call("move", str(grasp), "--clamp", "--ms", "100"))
        assert clamped.returncode == 0 and "clamped finger 1 q2: 90.00 -> 72" in clamped.stdout
        limits = await loop.run_in_executor(None, lambda: call("limits"))
        assert limits.returncode == 0 and "lo (rows q1..q4" in limits.stdout


def test_hand_bench_measures_something_plausible():
    from armhand.tools.bench.hand import format_rows, run_hand_bench

    rows = run_hand_bench(moves=10, state_seconds=0.5, rest_seconds=1.0, sync_moves=2)
    by_name = {r["measure"]: r for r in rows}
    rate = by_name["HandState rate"]
    assert 20 < rate["value"] <= rate["reference"] * 1.05  # never faster than the wire allows
    reply = by_name["move: request -> reply (p50)"]
    assert reply["value"] >= reply["reference"]  # a reply needs the move's wire time at least
    written = by_name["move: request -> handed to the port (p50)"]["value"]
    on_line = by_name["move: request -> first byte on the line (p50)"]
    assert 0 < written <= on_line["value"] + 0.2  # on the wire no sooner than handed to the port
    assert on_line["reference"] > 0  # the Zenoh echo of the same run
    for name in ("CPU at rest: hand server", "CPU at rest: SSC-32 simulator"):
        assert 0 < by_name[name]["value"] < 100 and by_name[name]["reference"] > 20  # its state rate
    assert by_name["synchronised start: least lead the hand needs"]["unit"] == "ms"
    text = format_rows(rows)
    assert "HandState rate" in text and "goal" in text and ">= 90% of the link maximum" in text


async def test_stop_cancels_a_move_queued_with_wait(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        q = np.full((4, 5), NAN)
        q[1, 1] = 80.0
        await cell.client.hand.move(q, ms=1500)
        q2 = q.copy()
        q2[1, 1] = 10.0
        queued = asyncio.create_task(cell.client.hand.move(q2, ms=100, mode="wait"))
        await asyncio.sleep(0.3)
        await cell.client.hand.stop()
        with pytest.raises(Refused) as error:
            await queued
        assert error.value.code == "busy" and "cancelled" in error.value.message
        await asyncio.sleep(0.2)
        assert len(cell.move_lines()) == 1  # the queued move never reached the controller
