"""`armhand replay`: a recorded run published again over real Zenoh, recorded again by the
recorder, and compared with the original entity by entity."""

from __future__ import annotations

import asyncio
import itertools
import re
import signal
import subprocess
import sys

import msgspec
import pytest
import rerun as rr

from armhand.client.monitor import entity_paths as paths
from armhand.client.monitor.pipeline import WireLogger
from armhand.client.monitor.streams import KeyStats
from armhand.client.recordings.replay import LOOP_GAP_S, YIELD_EVERY, ReplayProgress, replay
from armhand.client.recordings.wire_recording import WireMessage, read_wire
from armhand.runtime import Node
from armhand.schemas import KeySpace, encode
from armhand.schemas.arm import ArmState
from armhand.schemas.vision import VisionObjects
from tests.fixtures.cli_in_process import run_cli_blocking
from tests.fixtures.process_groups import OWN_GROUP, end_group
from tests.fixtures.zenoh_helpers import cli_flags, listen_config
from tests.monitor.monitor_harness import monitor_running, wait_until
from tests.monitor.recording import Recording
from tests.recordings.sample_run import ARM_STATES, CAMERA_FLAG, HAND_STATES, SampleRun

pytestmark = pytest.mark.timeout(90)

# Logged once per batch by design (the trail goes whole, at most every 0.2 s of stamps), so
# where the strips fall depends on the batches; compared by their points below.
BATCH_DEPENDENT = {paths.TOOL_PATH}
# When the recorder itself logged a row (Rerun's automatic timelines), not what it shows.
LOGGING_CLOCK = {"rerun.controls.RowId", "log_time", "log_tick"}


def picture(recording: Recording) -> dict[str, list[str]]:
    """What the viewer shows: every temporal row of every entity but the raw messages and
    the monitor's own remarks, without Rerun's row ids, as sortable text."""
    out = {}
    for entity, rows in recording.rows.items():
        if entity.startswith(paths.WIRE) or entity == paths.MONITOR_LOG or entity in BATCH_DEPENDENT:
            continue
        out[entity] = sorted(repr(sorted((k, v) for k, v in row.items() if k not in LOGGING_CLOCK
                                         and v is not None)) for row in rows)  # fmt: skip
    return out


def trail_points(recording: Recording) -> list:
    strips = recording.column(paths.TOOL_PATH, "LineStrips3D:strips")
    return max((strip[0] for strip in strips), key=len) if strips else []


def wire_payloads(recording: Recording) -> dict[str, list[bytes]]:
    return {entity: [row["payload"][0] for row in sorted(rows, key=lambda r: r[paths.TIME])]
            for entity, rows in recording.rows.items() if entity.startswith(paths.WIRE + "/")}  # fmt: skip


async def test_a_replay_recorded_again_shows_what_the_original_showed(sample_run: SampleRun, tmp_path,
                                                                      zenoh_endpoint):
    async with monitor_running(tmp_path, "--prefix", "armhand-replay", "--listen", zenoh_endpoint,
                               "--camera", CAMERA_FLAG) as m:  # fmt: skip
        result = await asyncio.to_thread(run_cli_blocking, "replay", str(sample_run.path), "--rate", "3",
                                         "--wait", "20", *cli_flags(zenoh_endpoint))  # fmt: skip
        assert result.returncode == 0, result.stderr
        await wait_until(lambda: m.pipeline.inbox.received >= sample_run.messages)
    # To the end of the recording, every message.
    assert re.search(rf"replayed ([0-9.]+) / \1 s of the recording, {sample_run.messages} messages", result.stderr)
    stats = {row["key"]: row for row in m.pipeline.stats.as_rows()}
    assert stats["armhand-replay/arm/state"]["messages"] == ARM_STATES
    assert stats["armhand-replay/hand/state"]["messages"] == HAND_STATES
    assert m.pipeline.stats.total_missing == 0

    original, again = Recording(sample_run.path), Recording(m.path)
    shown, shown_again = picture(original), picture(again)
    for entity in (paths.ARM_JOINTS, paths.HAND_JOINTS, paths.TF_ARM, paths.TF_HAND, paths.TARGET, "/log/arm",
                   "/log/hand", "/log/coord", f"{paths.VISION_3D}/cam0", paths.COORD_STEP):  # fmt: skip
        assert shown.get(entity), f"{entity} is not in the original recording"
    assert shown.keys() == shown_again.keys()
    for entity in shown:
        assert shown[entity] == shown_again[entity], entity
    original_trail, trail_again = trail_points(original), trail_points(again)
    shorter = min(len(original_trail), len(trail_again))
    assert shorter >= 2 and original_trail[:shorter] == trail_again[:shorter]
    # The messages themselves came through byte for byte.
    assert wire_payloads(original) == wire_payloads(again)


async def test_only_states_events_and_detections_are_published(tmp_path, zenoh_endpoint, monkeypatch):
    monkeypatch.setenv("ARMHAND_PREFIX", "armhand")  # the live cell's prefix: a replay must not take it unasked
    path = tmp_path / "crafted.rrd"
    state, objects = encode(ArmState(seq=1, run="r1", t=100.0)), encode(VisionObjects(camera="cam0", image_t=99.0))
    command = msgspec.msgpack.encode({"op": "mov", "q": [0.0] * 6})
    rec = rr.RecordingStream("armhand")
    rec.set_sinks(rr.FileSink(path))
    # The refused keys come before the last published one: the subscriber below has seen
    # everything the replay sent once that one arrives (one session, in order).
    WireLogger(rec, "armhand").log([
        ("armhand/arm/state", state, 100.0, 100.0), ("armhand/arm/cmd", command, 100.1, 100.1),
        ("armhand/hand/cmd/as/alice", command, 100.2, 100.2), ("armhand/lease/operator", b"", 100.3, 100.3),
        ("armhand/kin/arm/fk", command, 100.4, 100.4), ("armhand/vision/cam0/cmd", command, 100.5, 100.5),
        ("armhand/vision/cam0/objects", objects, 100.6, 100.6),
    ])  # fmt: skip
    rec.disconnect()

    for argv, prefix in (((), "armhand-replay"), (("--prefix", "armhand"), "armhand")):
        node = await Node.open(listen_config(zenoh_endpoint), KeySpace(prefix), "listener")
        seen: list[tuple[str, bytes]] = []
        try:
            node.subscribe("**", lambda key, payload, seen=seen: seen.append((key, payload)))
            result = await asyncio.to_thread(run_cli_blocking, "replay", str(path), "--rate", "10", "--wait", "20",
                                             *argv, *cli_flags(zenoh_endpoint))  # fmt: skip
            assert result.returncode == 0, result.stderr
            await wait_until(lambda seen=seen: any(key.endswith("/objects") for key, _ in seen))
        finally:
            node.close()
        assert seen == [(f"{prefix}/arm/state", state), (f"{prefix}/vision/cam0/objects", objects)]
        for key, why in (("arm/cmd", "a command key"), ("hand/cmd/as/alice", "a command key"),
                         ("lease/operator", "a motion-lease key"), ("kin/arm/fk", "a kinematics query key"),
                         ("vision/cam0/cmd", "a command key")):  # fmt: skip
            assert f"not publishing 1 message(s) on armhand/{key}: {why}" in result.stderr
    assert "which a live cell may use" in result.stderr


async def test_a_loop_goes_on_with_seq_and_time_as_one_stream(sample_run: SampleRun):
    recording = read_wire(sample_run.path)
    messages = list(recording.messages)
    sent: list[tuple[str, bytes]] = []
    stop = asyncio.Event()

    def publish(key: str, payload: bytes) -> None:
        sent.append((key, payload))
        if len(sent) >= 3 * len(messages):
            stop.set()

    progress = await replay(messages, publish, prefix="p", rate=50.0, loop=True, stop=stop)
    assert progress.passes == 3 and progress.published == 3 * len(messages)
    assert [payload for _, payload in sent[: len(messages)]] == [m.payload for m in messages]  # pass 1: as recorded
    by_key: dict[str, list[dict]] = {}
    for key, payload in sent:
        by_key.setdefault(key, []).append(msgspec.msgpack.decode(payload))
    for key in ("p/arm/state", "p/hand/state", "p/arm/event"):
        stats = KeyStats()
        for body in by_key[key]:
            assert stats.observe_seq(body["run"], body["seq"]) == 0, key  # no gap at a loop
        assert stats.out_of_order == 0 and len(stats.runs) == 1, key
        t = [body["t"] for body in by_key[key]]
        assert all(later > earlier for earlier, later in itertools.pairwise(t)), key
    arm = by_key["p/arm/state"]
    assert arm[ARM_STATES]["seq"] == arm[ARM_STATES - 1]["seq"] + 1
    period = recording.duration_s + LOOP_GAP_S
    assert arm[ARM_STATES]["t"] == pytest.approx(arm[0]["t"] + period)
    vision = by_key["p/vision/cam0/objects"]
    assert vision[1]["image_t"] == pytest.approx(vision[0]["image_t"] + period)


async def test_a_replay_far_behind_its_pace_still_hears_stop(sample_run: SampleRun):
    recorded = read_wire(sample_run.path)
    # Ten copies one after the other: more messages in a pass than are sent between looks at stop.
    messages = [WireMessage(m.key, m.payload, m.received + copy * (recorded.duration_s + 0.01), m.t)
                for copy in range(10) for m in recorded.messages]  # fmt: skip
    assert len(messages) > 2 * YIELD_EVERY
    stop, progress = asyncio.Event(), ReplayProgress()

    async def stop_once_publishing() -> None:
        while progress.published == 0:
            await asyncio.sleep(0)
        stop.set()

    stopper = asyncio.create_task(stop_once_publishing())
    async with asyncio.timeout(30):
        await replay(messages, lambda key, payload: None, prefix="p", rate=1e12, loop=True, stop=stop,
                     progress=progress)  # fmt: skip
    await stopper
    assert progress.passes == 1 and 0 < progress.published <= YIELD_EVERY + 1


def test_unusable_input_is_refused_with_usage(tmp_path, sample_run: SampleRun):
    not_rrd = tmp_path / "notes.rrd"
    not_rrd.write_text("not a recording")
    no_wire = tmp_path / "old.rrd"
    rec = rr.RecordingStream("armhand")
    rec.set_sinks(rr.FileSink(no_wire))
    rec.log("/plots/arm/joints", rr.Scalars([1.0]))
    rec.disconnect()
    cases = [
        ((str(tmp_path / "missing.rrd"),), "no such file"),
        ((str(not_rrd),), "is not a readable Rerun recording"),
        ((str(no_wire),), "holds no raw messages"),
        ((str(sample_run.path), "--rate", "0"), "--rate 0 is not a pace"),
        ((str(sample_run.path), "--prefix", "bad prefix"), "is not a plain key expression"),
        ((str(sample_run.path), "--wait", "-1"), "--wait -1 is negative"),
    ]
    for argv, reason in cases:
        result = run_cli_blocking("replay", *argv, "--no-multicast-scouting")
        assert result.returncode == 2, (argv, result.stderr)
        assert reason in result.stderr, (argv, result.stderr)


def test_ctrl_c_ends_a_looping_replay_cleanly(sample_run: SampleRun, zenoh_endpoint):
    process = subprocess.Popen([sys.executable, "-m", "armhand.client.cli.main", "replay", str(sample_run.path),
                                "--loop", "--wait", "0", *cli_flags(zenoh_endpoint, listen=True)],
                               stderr=subprocess.PIPE, text=True, **OWN_GROUP)  # fmt: skip
    try:
        assert process.stderr is not None
        line = ""
        while "in a loop" not in line:  # said once the session is open and the publishers are declared
            line = process.stderr.readline()
            assert line, "the replay ended before it started publishing"
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=30)
    finally:
        end_group(process)
    assert process.returncode == 0, err
    assert "armhand replay: replayed" in err
