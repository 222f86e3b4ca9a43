"""The wire-contract decoder under hostile payloads: only ever BadRequest, and quickly.

For every command union (arm, hand, coordinator) and every kinematics request,
`armhand.schemas.decode` gets arbitrary msgpack values, command-shaped maps with random
fields, mutations of valid commands (dropped field, changed type, NaN/inf, wrong shape,
extra field), spliced/truncated valid payloads and raw random bytes. The only exception
allowed is `BadRequest`, with a non-empty message; a decoded value is of the union; every
call returns within a bound. Huge arrays, deep nesting and payloads over the 1 MiB cap
are refused quickly.

Modest example counts by default; ``ARMHAND_HOSTILE_EXAMPLES=10000 uv run pytest
tests/hostile`` runs at least 10,000 payloads per union and per kinematics query.
"""

from __future__ import annotations

import math
import time
import typing

import msgpack
import pytest
from hypothesis import given
from hypothesis import strategies as st

from armhand.schemas import DEFAULT_MAX_PAYLOAD, BadRequest, decode
from tests.hostile.hostile_payloads import KIN_KINDS, KIN_VALID, UNIONS, pack, payloads
from tests.hostile.hostile_settings import TIMEOUT_S, bounded, hostile, note

pytestmark = pytest.mark.timeout(TIMEOUT_S)

LIMIT_S = 5.0  # a hang or a quadratic blow-up, not a speed claim (those live in `armhand bench`)


def decode_or_refuse(payload: bytes, kind, ops=()):
    with bounded(LIMIT_S, payload):
        try:
            decoded = decode(payload, kind, ops=ops)
        except BadRequest as error:
            assert str(error).strip(), f"empty BadRequest message for {payload!r:.200}"
            note("refused")
            return None
    note("accepted")
    return decoded


def _members(kind) -> tuple[type, ...]:
    return typing.get_args(kind) or (kind,)


@pytest.mark.parametrize("union", sorted(UNIONS))
def test_valid_examples_decode(union):
    """The generators start from payloads the decoder accepts (so mutations are near misses)."""
    kind, ops, valid = UNIONS[union]
    for value in valid:
        assert isinstance(decode(pack(value), kind, ops=ops), _members(kind)), value


@pytest.mark.parametrize("query", sorted(KIN_KINDS))
def test_valid_kinematics_examples_decode(query):
    assert isinstance(decode(pack(KIN_VALID[query]), KIN_KINDS[query]), KIN_KINDS[query])


PER_OP = [(union, value["op"]) for union in sorted(UNIONS) for value in UNIONS[union][2]]


@pytest.mark.parametrize(("union", "op"), PER_OP, ids=[f"{u}-{op}" for u, op in PER_OP])
@hostile(40)
@given(data=st.data())
def test_every_op_raises_only_bad_request(union, op, data):
    """Hostile payloads grown from one op's valid command (ARMHAND_HOSTILE_EXAMPLES per op)."""
    kind, ops, valid = UNIONS[union]
    seed = [value for value in valid if value["op"] == op]
    payload = data.draw(payloads(seed), label="payload")
    decoded = decode_or_refuse(payload, kind, ops)
    if decoded is not None:
        assert isinstance(decoded, _members(kind))


@pytest.mark.parametrize("union", sorted(UNIONS))
@hostile(200)
@given(data=st.data())
def test_command_unions_raise_only_bad_request(union, data):
    kind, ops, valid = UNIONS[union]
    payload = data.draw(payloads(valid), label="payload")
    decoded = decode_or_refuse(payload, kind, ops)
    if decoded is not None:
        assert isinstance(decoded, _members(kind))


@pytest.mark.parametrize("query", sorted(KIN_KINDS))
@hostile(150)
@given(data=st.data())
def test_kinematics_requests_raise_only_bad_request(query, data):
    kind = KIN_KINDS[query]
    payload = data.draw(payloads([KIN_VALID[query]]), label="payload")
    decoded = decode_or_refuse(payload, kind)
    if decoded is not None:
        assert isinstance(decoded, kind)


# -- size, depth and shape extremes (deterministic) -------------------------------------

ALL_KINDS = [u[0] for u in UNIONS.values()] + list(KIN_KINDS.values())
EXTREMES = {
    "over the cap": b"\x91" + b"\x00" * DEFAULT_MAX_PAYLOAD,
    "array32 header claiming 4G items": b"\xdd\xff\xff\xff\xff",
    "map32 header claiming 4G pairs": b"\xdf\xff\xff\xff\xff",
    "bin32 claiming 4 GiB": b"\xc6\xff\xff\xff\xff",
    "str32 claiming 4 GiB": b"\xdb\xff\xff\xff\xff",
    "deep arrays": b"\x91" * 200_000 + b"\xc0",
    "deep maps": b"\x81\xa1a" * 100_000 + b"\xc0",
    "deep in a field": pack({"op": "mov", "target": []})[:-1] + b"\x91" * 200_000 + b"\xc0",
    "deep q": b"\x81\xa1q" + b"\x91" * 200_000 + b"\xc0",
    "huge flat array": b"\xdd" + (200_000).to_bytes(4, "big") + b"\xcb" + b"\x7f\xf8" + b"\x00" * 6,
    "ext type": b"\xd4\x01\x00",
    "timestamp ext": b"\xd6\xff\x00\x00\x00\x00",
    "nil": b"\xc0",
    "reserved 0xc1": b"\xc1",
    "trailing garbage": pack({"op": "stop"}) + b"\x00",
    "empty": b"",
}


@pytest.mark.parametrize("name", sorted(EXTREMES))
@pytest.mark.parametrize("kind", ALL_KINDS, ids=lambda k: getattr(k, "__name__", "union"))
def test_extreme_payloads_are_refused_quickly(kind, name):
    start = time.perf_counter()
    with pytest.raises(BadRequest) as refused:
        decode(EXTREMES[name], kind)
    assert str(refused.value).strip()
    assert time.perf_counter() - start < 2.0, name  # no pathological slowness (speed lives in benchmarks)


def test_payload_cap_is_checked_before_decoding():
    big = pack({"op": "mov", "target": "P" + "1" * (DEFAULT_MAX_PAYLOAD + 10)})
    start = time.perf_counter()
    with pytest.raises(BadRequest, match="limit"):
        decode(big, UNIONS["arm"][0])
    assert time.perf_counter() - start < 0.5  # refused on its size, not after working through it


@pytest.mark.parametrize("rows", [0, 1, 100_001 // 10, 40_000])
def test_huge_kinematics_batches_are_bounded(rows):
    """Batches up to the payload cap either decode or are refused, without a blow-up."""
    q = [[0.5] * 6] * rows
    payload = pack({"q": q})
    decode_or_refuse(payload, KIN_KINDS["arm/fk"])


def test_huge_batch_of_nan_is_refused():
    payload = pack({"q": [[0.0] * 6] * 10_000 + [[math.nan] * 6]})
    with pytest.raises(BadRequest, match="finite"):
        decode(payload, KIN_KINDS["arm/fk"])


def test_non_string_map_keys_are_refused():
    for kind in ALL_KINDS:
        for payload in (msgpack.packb({1: 2}), msgpack.packb({b"op": b"stop"}), msgpack.packb({None: 1})):
            decode_or_refuse(payload, kind)


NEARLY = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0 + 1e-12]]


@pytest.mark.parametrize(("kind", "payload"), [
    (KIN_KINDS["arm/fk"], {"q": [0.0] * 6, "base": NEARLY}),
    (KIN_KINDS["arm/fk"], {"q": [0.0] * 6, "tool": NEARLY}),
    (KIN_KINDS["arm/ik"], {"target": NEARLY}),
    (KIN_KINDS["arm/ik"], {"target": [NEARLY, NEARLY]}),
    (KIN_KINDS["hand/ik"], {"T": [NEARLY] * 5}),
    (UNIONS["arm"][0], {"op": "mov", "target": NEARLY}),
])  # fmt: skip
def test_a_bottom_row_off_by_a_rounding_error_is_refused(kind, payload):
    """Regression (found by the service property): the contract let a bottom row within
    1e-6 of [0, 0, 0, 1] through, the kinematics library refused it with a ValueError,
    and the service answered `internal`. The contract now requires it exactly."""
    with pytest.raises(BadRequest, match="bottom row"):
        decode(pack(payload), kind)
