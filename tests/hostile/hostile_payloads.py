"""Generators of hostile wire payloads: arbitrary msgpack values, mutations of valid
commands, raw bytes; plus one valid example of every command op and kinematics query."""

from __future__ import annotations

import math

import msgpack
import numpy as np
from hypothesis import strategies as st

from armhand.kinematics import RV2A, Talos
from armhand.schemas import arm, coord, hand, kin

IDENTITY = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
VEC = [300.0, 0.0, 400.0, 180.0, 0.0, 180.0]
Q6 = [10.0, 20.0, 100.0, 5.0, 40.0, 15.0]
HAND_Q = [[10.0, 20.0, None, 5.0, 0.0] for _ in range(4)]  # a hand move: None leaves a joint
HAND_Q_FULL = [[0.0] * 5] + [[20.0] * 5 for _ in range(3)]  # q1 (row 0) is fixed at 0 on the Talos

ARM_VALID = {
    "cntl": {"on": True}, "servo": {"on": False}, "stop": {}, "reset": {},
    "set_position": {"name": "P1", "target": VEC, "flag": 7}, "set_joints": {"name": "J1", "q": Q6},
    "tool": {"target": [0.0, 0.0, 120.0, 0.0, 0.0, 0.0]}, "base": {"target": IDENTITY},
    "mov": {"target": "P1", "flag": 7, "mode": "wait", "client": "me"}, "mvs": {"target": VEC, "mode": "now"},
    "mvj": {"target": Q6}, "mvt": {"target": VEC, "straight": True},
    "mvr": {"targets": ["P1", "P2", VEC]}, "mvr2": {"targets": ["P1", "P2", "P3"]},
    "mvr3": {"targets": ["P1", IDENTITY, "P3"]}, "mvc": {"targets": ["P1", "P2", "P3"]},
    "spd": {"value": 100.0}, "ovrd": {"value": 50}, "jovrd": {"value": 50}, "accel": {"acc": 100, "dec": 200},
    "get_state": {}, "wait_stop": {"timeout_s": 5.0}, "get_position": {}, "get_flag": {}, "get_joints": {},
    "acquire": {"client": "me"}, "release": {"client": "me"},
}  # fmt: skip
HAND_VALID = {
    "move": {"q": HAND_Q, "ms": 500, "clamp": True, "mode": "wait"},
    "move_pulses": {"pw": {"7": 1500, "31": 1400}, "ms": 100}, "home": {"mode": "now"}, "stop": {},
    "wait_stop": {"timeout_s": 1.0},
    "get_state": {}, "limits": {}, "acquire": {"client": "me"}, "release": {"client": "me"},
}  # fmt: skip
COORD_VALID = {
    "run": {"sequence": {"name": "s", "steps": [
        {"name": "a", "arm": {"op": "mov", "target": "P1"}, "hand": {"op": "move", "q": HAND_Q}, "settle_ms": 10},
        {"pose": "home"}, {"shape": "open"},
        {"vision": {"label": "cup", "offset": [0.0] * 6, "op": "mvs", "flag": 7}}]}},
    "stop": {}, "status": {},
}  # fmt: skip
KIN_VALID = {
    "arm/fk": {"q": [Q6, Q6], "tool": [0.0, 0.0, 120.0, 0.0, 0.0, 0.0], "base": IDENTITY},
    "arm/ik": {"target": [[float(x) for x in row] for row in RV2A().fk(Q6)[0]], "tool": None},
    "arm/duration": {"from_q": Q6, "op": "mvs", "target": VEC, "spd": 100.0, "ovrd": 50, "flag": 7},
    "hand/fk": {"q": HAND_Q_FULL},
    "hand/ik": {"gen": [[float(x) for x in row] for row in Talos().gencoords(np.array(HAND_Q_FULL))]},
    "system/fk": {"arm_q": Q6, "hand_q": HAND_Q_FULL, "base": VEC},
}  # fmt: skip


def with_op(valid: dict[str, dict]) -> list[dict]:
    return [{"op": op, **fields} for op, fields in valid.items()]


# (kind, ops, valid payloads) for every decoder the services declare.
UNIONS = {
    "arm": (arm.ArmCommand, tuple(ARM_VALID), with_op(ARM_VALID)),
    "hand": (hand.HandCommand, tuple(HAND_VALID), with_op(HAND_VALID)),
    "coord": (coord.CoordCommand, tuple(COORD_VALID), with_op(COORD_VALID)),
}
KIN_KINDS = {
    "arm/fk": kin.ArmFkRequest, "arm/ik": kin.ArmIkRequest, "arm/duration": kin.ArmDurationRequest,
    "hand/fk": kin.HandFkRequest, "hand/ik": kin.HandIkRequest, "system/fk": kin.SystemFkRequest,
}  # fmt: skip

FIELD_NAMES = sorted({k for table in (ARM_VALID, HAND_VALID, COORD_VALID, KIN_VALID) for f in table.values() for k in f}
                     | {"op", "sequence", "steps", "name", "arm", "hand", "vision", "label", "v", "seq"})
OPS = sorted(set(ARM_VALID) | set(HAND_VALID) | set(COORD_VALID) | {"", "MOV", "op"})

# -- arbitrary msgpack-encodable values ------------------------------------------------

scalars = (
    st.none() | st.booleans()
    | st.integers(min_value=-(2**63), max_value=2**64 - 1)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 1e308, 5e-324, 0, 1, -1, 65535, 65536, 2**63 - 1])
    | st.text(max_size=20) | st.sampled_from(OPS + FIELD_NAMES + ["P1", "J1", "P_CURR", "now", "wait"])
    | st.binary(max_size=20)
)
keys = st.sampled_from(FIELD_NAMES) | st.text(max_size=8) | st.integers(-5, 5) | st.binary(max_size=4) | st.none()


def _containers(children):
    return (
        st.lists(children, max_size=7)
        | st.dictionaries(keys, children, max_size=6)
        # Command-shaped maps: a (possibly valid) op and known field names.
        | st.fixed_dictionaries({"op": st.sampled_from(OPS)}, optional={k: children for k in FIELD_NAMES if k != "op"})
    )


values = st.recursive(scalars, _containers, max_leaves=30)
command_like = st.fixed_dictionaries({"op": st.sampled_from(OPS)}).flatmap(
    lambda head: st.dictionaries(st.sampled_from(FIELD_NAMES), values, max_size=5).map(lambda d: {**d, **head}))


def pack(value) -> bytes:
    return msgpack.packb(value, use_bin_type=True, strict_types=False)


# -- mutations of valid commands --------------------------------------------------------


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, (*prefix, i))


def _replace(value, path, new):
    if not path:
        return new
    head, rest = path[0], path[1:]
    if isinstance(value, dict):
        out = dict(value)
        out[head] = _replace(value[head], rest, new)
        return out
    out = list(value)
    out[head] = _replace(value[head], rest, new)
    return out


def _drop(value, path):
    if not path:
        return None
    head = path[-1]

    def rebuild(v, i=0):
        if i == len(path) - 1:
            if isinstance(v, dict):
                return {k: x for k, x in v.items() if k != head}
            return [x for j, x in enumerate(v) if j != head]
        out = dict(v) if isinstance(v, dict) else list(v)
        out[path[i]] = rebuild(v[path[i]], i + 1)
        return out
    return rebuild(value)


def _wrap(v):
    return [v]


@st.composite
def mutated(draw, valid: list[dict]):
    """A valid payload with 1..3 mutations: drop a field, change a type, a non-finite
    number, a wrong shape (wrap or truncate a list), an extra field."""
    value = draw(st.sampled_from(valid))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(value))
        path = draw(st.sampled_from(paths))
        kind = draw(st.integers(0, 5))
        if kind == 0 and path:
            value = _drop(value, path)
        elif kind == 1:
            value = _replace(value, path, draw(values))
        elif kind == 2:
            value = _replace(
                value, path, draw(st.sampled_from([math.nan, math.inf, -math.inf, None, True, "1", b"1", 1e309]))
            )
        elif kind == 3:
            value = _replace(value, path, _wrap(_get(value, path)))
        elif kind == 4 and isinstance(target := _get(value, path), list) and target:
            value = _replace(value, path, target[:-1] if draw(st.booleans()) else target + target[-1:])
        else:
            container_paths = [p for p in paths if isinstance(_get(value, p), dict)]
            if container_paths:
                where = draw(st.sampled_from(container_paths))
                extra = {**_get(value, where), draw(st.sampled_from(FIELD_NAMES) | st.text(max_size=6)): draw(values)}
                value = _replace(value, where, extra)
        if not isinstance(value, dict | list):
            break
    return value


def _get(value, path):
    for p in path:
        value = value[p]
    return value


@st.composite
def perturbed(draw, valid: list[dict]):
    """A valid payload whose numbers are replaced by arbitrary finite ones (1e308, 5e-324,
    -0.0, huge ints...): the shape stays valid, so these reach the handlers."""
    value = draw(st.sampled_from(valid))
    finite = st.floats(allow_nan=False, allow_infinity=False) | st.integers(-(2**63), 2**63 - 1)
    for path in list(_paths(value)):
        if isinstance(leaf := _get(value, path), float | int) and not isinstance(leaf, bool) and draw(st.booleans()):
            value = _replace(value, path, draw(finite))
    return value


def payloads(valid: list[dict]):
    """Every family of hostile payload, as bytes."""
    return st.one_of(
        values.map(pack),
        command_like.map(pack),
        mutated(valid).map(pack),
        perturbed(valid).map(pack),
        st.binary(max_size=200),
        # A valid payload with random bytes spliced in, or truncated.
        st.tuples(st.sampled_from(valid).map(pack), st.integers(0, 400), st.binary(max_size=8)).map(
            lambda t: t[0][: t[1] % (len(t[0]) + 1)] + t[2] + t[0][t[1] % (len(t[0]) + 1) + 1:]),
    )
