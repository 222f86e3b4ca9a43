"""Every op of a device's command set is a method of its client without being written:
`DeviceClient.__getattr__` builds it from the schema (fields as keywords, the op's reply
struct back), and BlockingCell sees those methods as the coroutines they are. Against the
arm server on the CR1 simulator over a real pty: one for the module (the tests only switch
CNTL on and set OVRD, each to what it then reads), on the module's event loop."""

from __future__ import annotations

import asyncio
import inspect
from collections.abc import AsyncIterator

import pytest
import pytest_asyncio

from armhand.client import BlockingCell, Refused
from armhand.client.device import DeviceClient
from armhand.schemas.arm import ARM, FlagReply, JointsReply, MoveReply, OvrdReply, PositionReply, StatusReply
from tests.fixtures.arm_cell import PREFIX, ArmCell, arm_cell
from tests.fixtures.zenoh_helpers import free_port

pytestmark = [pytest.mark.timeout(60), pytest.mark.asyncio(loop_scope="module")]


@pytest_asyncio.fixture(loop_scope="module", scope="module")
async def cell(tmp_path_factory) -> AsyncIterator[ArmCell]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    async with arm_cell(tmp_path_factory.mktemp("generic-ops"), endpoint) as started:
        yield started


async def test_each_op_is_a_method_built_from_its_struct(cell):
    generic = DeviceClient(cell.client.connection, ARM)  # no friendly method at all
    assert (await generic.cntl(on=True)).control is True
    assert isinstance(await generic.get_flag(), FlagReply)
    assert (await generic.ovrd(value=80)).ovrd == 80
    with pytest.raises(Refused) as refused:
        await generic.ovrd(value=0)  # the schema's range, checked before sending
    assert refused.value.code == "bad_request" and "nothing reached" in refused.value.message
    with pytest.raises(TypeError):
        await generic.ovrd(80)  # fields go by name, as in the contract
    with pytest.raises(AttributeError):
        generic.teleport  # noqa: B018 - the lookup is what is tested

    signature = inspect.signature(generic.mov)
    assert signature.return_annotation is MoveReply
    assert signature.parameters["target"].kind is inspect.Parameter.KEYWORD_ONLY
    assert "get_flag" in dir(generic) and "mvr3" in dir(cell.arm)
    assert inspect.iscoroutinefunction(generic.get_joints)


async def test_blocking_cell_calls_the_generic_ops_too(cell):
    # The server runs on this loop: the blocking calls wait in a thread of their own.
    blocking = await asyncio.to_thread(BlockingCell, prefix=PREFIX, connect=[cell.endpoint],
                                       multicast_scouting=False)
    try:
        def script() -> list:
            generic = blocking.wrap(DeviceClient(blocking.cell.connection, ARM))
            generic.cntl(on=True)
            return [
                generic.get_flag(),
                generic.get_joints(),
                generic.ovrd(value=70),
                blocking.arm.get_position(),  # a friendly method
                blocking.arm.command("get_state"),
            ]

        replies = await asyncio.to_thread(script)
    finally:
        await asyncio.to_thread(blocking.close)
    assert [type(r) for r in replies] == [FlagReply, JointsReply, OvrdReply, PositionReply, StatusReply]
    assert replies[2].ovrd == 70
