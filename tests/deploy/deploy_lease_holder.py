"""A person's program in the attack tests: takes the arm's and the hand's motion lease as CLIENT,
under the identity its Zenoh config gives it (alice's certificate: P/lease/alice/CLIENT),
prints one JSON line {"holding": ..., "identity": ...}, and holds on until it is killed:

    python deploy_lease_holder.py ZENOH_CONFIG CLIENT"""

from __future__ import annotations

import asyncio
import json
import sys

from armhand.client.cell import Cell
from armhand.client.lease import lease


async def main(config: str, client_id: str) -> None:
    cell = await Cell.open(zenoh_config=config, name="lease-holder")
    async with lease(cell, client_id):
        print(json.dumps({"holding": client_id, "identity": cell.identity}), flush=True)
        await asyncio.Event().wait()


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], sys.argv[2]))
