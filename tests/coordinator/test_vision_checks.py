"""Check steps without devices: the detection after the moves against the expected place,
and the contract's check step and results."""

from __future__ import annotations

import asyncio
import time

import msgspec
import pytest

from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.vision import VisionTracker
from armhand.coordinator.vision_checks import check_seen_at
from armhand.schemas import decode, encode
from armhand.schemas.coord import CheckResult, CoordState, Sequence
from tests.coordinator.test_planning import seen

CELL = load_cell_config()
PLACE = {"label": "cube", "at": [300.0, 150.0, 30.0, 0.0, 0.0, 0.0], "within_mm": 10.0}


async def test_a_detection_within_the_limit_passes_and_one_beyond_fails_naming_the_distance():
    tracker = VisionTracker(CELL)
    seen(tracker, (306.0, 158.0, 30.0), age_s=0.0)
    ok = await check_seen_at(tracker, "check the place", PLACE, since=time.time() - 1.0)
    assert ok.ok and ok.error_mm == pytest.approx(10.0) and ok.limit_mm == 10.0
    assert "10.0 mm from (300.0, 150.0, 30.0)" in ok.message
    seen(tracker, (300.0, 175.0, 30.0), age_s=0.0)
    miss = await check_seen_at(tracker, "check the place", PLACE, since=time.time() - 1.0)
    assert not miss.ok and miss.error_mm == pytest.approx(25.0)
    assert "25.0 mm from where it should be" in miss.message and "at most 10 mm" in miss.message


async def test_only_an_image_taken_after_the_moves_ended_counts():
    tracker = VisionTracker(CELL)
    seen(tracker, (350.0, 0.0, 30.0), age_s=0.0)  # before the place: still where it was picked up
    since = time.time()
    checking = asyncio.ensure_future(check_seen_at(tracker, "check", PLACE, since=since, timeout=10.0))
    await asyncio.sleep(0)
    assert not checking.done()
    seen(tracker, (300.0, 150.0, 30.0), age_s=-0.01)  # the next image: at its place
    result = await asyncio.wait_for(checking, 10.0)
    assert result.ok and result.error_mm == pytest.approx(0.0, abs=1e-6)


async def test_no_fresh_detection_fails_the_check_saying_so():
    tracker = VisionTracker(CELL)
    seen(tracker, (300.0, 150.0, 30.0), age_s=0.0)
    result = await check_seen_at(tracker, "check", PLACE, since=time.time() + 1.0, timeout=0.05)
    assert not result.ok and result.error_mm is None
    assert "cube not seen" in result.message and "after the moves ended" in result.message


def test_a_check_step_stands_alone_and_results_are_optional_in_the_state():
    sequence = {"name": "s", "steps": [{"check": PLACE}]}
    assert msgspec.convert(sequence, Sequence).steps[0].check.within_mm == 10.0
    with pytest.raises(msgspec.ValidationError, match="a check step has no arm or hand part"):
        msgspec.convert({"name": "s", "steps": [{"shape": "open", "check": PLACE}]}, Sequence)
    with pytest.raises(msgspec.ValidationError, match="or a check alone"):
        msgspec.convert({"name": "s", "steps": [{"name": "nothing"}]}, Sequence)
    with pytest.raises(msgspec.ValidationError, match="within_mm"):
        msgspec.convert({"name": "s", "steps": [{"check": {**PLACE, "within_mm": 0}}]}, Sequence)
    # A state from a coordinator without checks still decodes; one with checks round-trips.
    old = encode({"t": 1.0, "seq": 1, "state": "done"})
    assert decode(old, CoordState).checks == []
    result = CheckResult(name="check", label="cube", ok=False, error_mm=25.0, limit_mm=10.0, message="far")
    assert decode(encode(CoordState(state="aborted", checks=[result])), CoordState).checks == [result]
