"""The wire contract: round trips through plain msgpack, and every refusal case."""

from __future__ import annotations

import math

import msgpack
import pytest

from armhand.schemas import BadRequest, KeySpace, arm, coord, decode, encode, events, hand, kin, ops_of, vision
from armhand.schemas.export import default_dir, schema_documents

EYE = [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
Q0 = [[0.0] * 5 for _ in range(4)]
ARM_OPS = ops_of(*arm.ARM_COMMANDS)


def refuse(body, kind=arm.ArmCommand, **kw) -> str:
    payload = body if isinstance(body, bytes) else msgpack.packb(body)
    with pytest.raises(BadRequest) as error:
        decode(payload, kind, **kw)
    return str(error.value)


ARM_EXAMPLES = [
    {"op": "cntl", "on": True},
    {"op": "servo", "on": False},
    {"op": "stop"},
    {"op": "reset"},
    {"op": "set_position", "name": "P1", "target": [300.0, -100.0, 400.0, 180.0, 0.0, 180.0], "flag": 7},
    {"op": "set_position", "name": "P0", "current": True},
    {"op": "set_joints", "name": "J1", "q": [0.0, 0.0, 90.0, 0.0, 40.0, 0.0]},
    {"op": "tool", "target": "P_NTOOL"},
    {"op": "base", "target": EYE},
    {"op": "mov", "target": "P1*P3", "mode": "now"},
    {"op": "mvs", "target": [300.0, 0.0, 400.0, 180.0, 0.0, 180.0], "flag": 6, "mode": "wait"},
    {"op": "mvj", "target": "J1"},
    {"op": "mvj", "target": [0.0, 0.0, 90.0, 0.0, 0.0, 0.0]},
    {"op": "mvt", "target": [0.0, 0.0, 50.0, 0.0, 0.0, 0.0], "straight": True},
    {"op": "mvr", "targets": ["P1", "P2", [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]]},
    {"op": "mvr2", "targets": ["P1", "P2", "P3"]},
    {"op": "mvr3", "targets": ["P1", "P2", "P3"]},
    {"op": "mvc", "targets": ["P1", "P2", "P3"]},
    {"op": "spd", "value": 400.0},
    {"op": "ovrd", "value": 50},
    {"op": "jovrd", "value": 60},
    {"op": "accel", "acc": 60, "dec": 70},
    {"op": "get_state"},
    {"op": "wait_stop", "timeout_s": 5.0},
    {"op": "get_position"},
    {"op": "get_flag"},
    {"op": "get_joints"},
    {"op": "acquire", "client": "operator-1"},
    {"op": "release", "client": "operator-1"},
]


@pytest.mark.parametrize("body", ARM_EXAMPLES, ids=lambda b: b["op"])
def test_every_arm_command_round_trips_through_plain_msgpack(body):
    command = decode(msgpack.packb(body), arm.ArmCommand, ops=ARM_OPS)
    again = msgpack.unpackb(encode(command))
    for field, value in body.items():
        assert again[field] == value
    assert decode(msgpack.packb(again), arm.ArmCommand) == command


HAND_EXAMPLES = [
    {"op": "move", "q": [[None] * 4 + [10.0], *Q0[1:]], "ms": 500, "clamp": True},
    {"op": "move_pulses", "pw": {"15": 1500, "28": 900}, "ms": 200},
    {"op": "stop"},
    {"op": "wait_stop", "timeout_s": 2.0},
    {"op": "get_state"},
    {"op": "limits"},
]


@pytest.mark.parametrize("body", HAND_EXAMPLES, ids=lambda b: b["op"])
def test_every_hand_command_round_trips(body):
    command = decode(msgpack.packb(body), hand.HandCommand)
    assert decode(encode(command), hand.HandCommand) == command
    assert msgpack.unpackb(encode(command))["op"] == body["op"]


def test_publications_round_trip_and_plain_msgpack_reads_them():
    messages = [
        (arm.ArmState(connected=True, q=[0.0, 0.0, 90.0, 0.0, 0.0, 0.0], alarm=arm.Alarm(no=5640, message="busy")), arm.ArmState),
        (hand.HandState(moving=True, pw={"15": 1500}), hand.HandState),
        (events.Event(kind="done", op="mov", data={"seconds": 1.5}), events.Event),
        (coord.CoordState(state="running", sequence="pick", step=2, steps=6), coord.CoordState),
        (vision.VisionObjects(camera="cam0", image_t=1.5, objects=[vision.VisionObject(id="1", label="cube", pose=[1.0, 2.0, 3.0, 0.0, 0.0, 0.0])]), vision.VisionObjects),
    ]
    for message, kind in messages:
        plain = msgpack.unpackb(encode(message))
        assert {"v", "seq", "run", "t"} <= plain.keys()
        back = decode(msgpack.packb(plain), kind)
        assert encode(back) == encode(message)
    state = msgpack.unpackb(encode(hand.HandState()))
    assert len(state["q"]) == 4 and len(state["q"][0]) == 5 and math.isnan(state["q"][0][0])


def test_kinematics_and_coordinator_requests_round_trip():
    cases = [
        ({"q": [0, 0, 90, 0, 0, 0]}, kin.ArmFkRequest),
        ({"q": [[0, 0, 90, 0, 0, 0], [10, 20, 90, 0, 30, 0]], "tool": [0, 0, 100, 0, 0, 0]}, kin.ArmFkRequest),
        ({"target": [[300, 0, 400, 180, 0, 180]] * 3, "base": EYE}, kin.ArmIkRequest),
        ({"target": EYE}, kin.ArmIkRequest),
        ({"from_q": [0, 0, 90, 0, 0, 0], "op": "mvs", "target": [300, 0, 400, 180, 0, 180], "spd": 200}, kin.ArmDurationRequest),
        ({"q": Q0}, kin.HandFkRequest),
        ({"gen": [[0.0] * 5] * 5}, kin.HandIkRequest),
        ({"arm_q": [0, 0, 90, 0, 0, 0], "hand_q": Q0}, kin.SystemFkRequest),
        ({"op": "run", "name": "pick"}, coord.CoordCommand),
        ({"op": "run", "sequence": {"name": "s", "steps": [{"arm": {"op": "mov", "target": "P1"}, "hand": {"op": "move", "q": Q0}, "settle_ms": 100}]}}, coord.CoordCommand),
    ]
    for body, kind in cases:
        value = decode(msgpack.packb(body), kind)
        assert decode(encode(value), kind) == value


@pytest.mark.parametrize(
    ("body", "kind", "field"),
    [
        ({"op": "mov", "target": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}, arm.ArmCommand, "target"),  # 4x4 that is 3x4
        ({"op": "mov", "target": [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]]}, arm.ArmCommand, "target"),  # 4x3
        ({"op": "move", "q": [[0.0] * 4] * 5}, hand.HandCommand, "q"),  # 5x4 instead of 4x5
        ({"op": "mov", "target": [1, 2, 3, 4, 5, float("nan")]}, arm.ArmCommand, "target[5]"),
        ({"op": "mov", "target": [1, 2, 3, 4, 5, float("inf")]}, arm.ArmCommand, "target[5]"),
        ({"op": "move", "q": [[float("inf")] * 5] + Q0[1:]}, hand.HandCommand, "q[0][0]"),
        ({"op": "set_joints", "name": "J1", "q": [0, 0, float("nan"), 0, 0, 0]}, arm.ArmCommand, "q[2]"),
        ({"op": "cntl", "on": "yes"}, arm.ArmCommand, "on"),
        ({"op": "cntl"}, arm.ArmCommand, "on"),
        ({"op": "ovrd", "value": 0}, arm.ArmCommand, "value"),
        ({"op": "spd", "value": 9000}, arm.ArmCommand, "value"),
        ({"op": "mov", "target": "X1"}, arm.ArmCommand, "target"),
        ({"op": "mov", "target": "P1", "flag": 8}, arm.ArmCommand, "flag"),
        ({"op": "mov", "target": "P1", "mode": "later"}, arm.ArmCommand, "mode"),
        ({"op": "mov", "target": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}, arm.ArmCommand, "bottom row"),
        ({"op": "mov", "target": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, arm.ArmCommand, "orthonormal"),
        ({"op": "move_pulses", "pw": {"40": 1500}}, hand.HandCommand, "pw"),
        ({"op": "move_pulses", "pw": {"15": 3000}}, hand.HandCommand, "pw"),
        ({"target": [[0.0] * 5] * 3}, kin.ArmIkRequest, "target"),
        ({"q": [0, 0, 90, 0, 0]}, kin.ArmFkRequest, "q"),
        ({"T": [EYE] * 4}, kin.HandIkRequest, "T"),
    ],
)
def test_refusals_name_the_field(body, kind, field):
    assert field in refuse(body, kind)


def test_unknown_op_lists_the_accepted_ones():
    message = refuse({"op": "teleport"}, ops=ARM_OPS)
    assert "teleport" in message and "mov" in message and "accepted ops" in message


def test_unknown_and_missing_fields_are_refused():
    assert "tagret" in refuse({"op": "mov", "tagret": "P1"})
    assert "target" in refuse({"op": "mov"})
    assert "op" in refuse({"target": "P1"}, ops=ARM_OPS)


def test_not_msgpack_wrong_types_and_deep_nesting_are_refused():
    assert "MessagePack" in refuse(b"\xc1\xff\x00")
    assert "object" in refuse(msgpack.packb([1, 2, 3]))
    assert refuse(msgpack.packb("mov"))
    nested = b"\x91" * 100_000 + msgpack.packb(0.0)  # 100,000 one-element arrays deep
    refuse(b"\x82" + msgpack.packb("op") + msgpack.packb("mov") + msgpack.packb("target") + nested)
    refuse(b"\x81" + msgpack.packb("target") + nested, kin.ArmIkRequest)


def test_payload_cap_default_and_configurable():
    huge = msgpack.packb({"op": "mov", "target": "P1", "pad": "x" * (1 << 20)})
    assert "limit is 1048576" in refuse(huge)
    small = msgpack.packb({"op": "mvr", "targets": ["P1", "P2", "P3"]})
    assert "limit is 10 bytes" in refuse(small, max_bytes=10)
    assert "at most" in refuse({"q": [[0.0] * 6] * 100_001}, kin.ArmFkRequest, max_bytes=1 << 24)


def test_key_space_builds_every_key_from_the_prefix():
    keys = KeySpace("lab2/cell")
    assert keys.arm_cmd == "lab2/cell/arm/cmd"
    assert keys.hand_state == "lab2/cell/hand/state"
    assert keys.kin("arm/ik") == "lab2/cell/kin/arm/ik"
    assert keys.vision_objects("cam0") == "lab2/cell/vision/cam0/objects"
    assert keys.alive("arm") == "lab2/cell/alive/arm"
    assert keys.lease("op1") == "lab2/cell/lease/op1"
    with pytest.raises(ValueError):
        KeySpace("bad prefix/*")
    with pytest.raises(ValueError):
        keys.kin("arm/teleport")


def test_committed_json_schemas_are_current():
    documents = schema_documents()
    folder = default_dir()
    stale = [name for name, text in documents.items() if not (folder / name).exists() or (folder / name).read_text() != text]
    extra = sorted(p.name for p in folder.glob("*.json") if p.name not in documents)
    assert not stale and not extra, f"stale {stale}, extra {extra}: run `uv run armhand schema`"
