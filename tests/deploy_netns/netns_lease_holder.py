"""An operator's program on C that takes exclusive motion control and starts a long arm move,
then just holds on (until the test kills it):

    python netns_lease_holder.py ZENOH_CONFIG CLIENT_ID JOVRD Q1 ... Q6

Prints one JSON line {"moving": true, "predicted_s": ...} once the move is accepted."""

from __future__ import annotations

import asyncio
import json
import sys

from armhand.client.cell import Cell
from armhand.client.lease import lease


async def main(config: str, client_id: str, jovrd: int, target: list[float]) -> None:
    cell = await Cell.open(zenoh_config=config, name="lease-holder")
    async with lease(cell, client_id):
        await cell.arm.jovrd(jovrd)  # slow, so the move is still running when we die
        reply = await cell.arm.mvj(target)
        print(json.dumps({"moving": True, "predicted_s": reply.get("predicted_s")}), flush=True)
        await asyncio.Event().wait()


if __name__ == "__main__":
    config, client_id, jovrd, *q = sys.argv[1:]
    asyncio.run(main(config, client_id, int(jovrd), [float(v) for v in q]))
