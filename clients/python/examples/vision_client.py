"""How a camera PC plugs into the cell: publish detections on <prefix>/vision/<camera>/objects.

Only `eclipse-zenoh` and `msgpack` are needed on the camera PC (no armhand install). Replace
`detect()` with your detector; poses are in the CAMERA frame (the coordinator maps them to
the world with the camera's extrinsics from its cell file), as MELFA vectors
[x, y, z, a, b, c] (mm, deg) or 4x4 matrices. `image_t` is when the image was taken: the
coordinator refuses detections older than its max_age_s.

    python vision_client.py --connect tcp/<router-or-cell-pc>:7447 --camera cam0
"""

from __future__ import annotations

import argparse
import json
import secrets
import time

import msgpack
import zenoh


def detect() -> list[dict]:
    """Your detector here. This one sees a cube 770 mm in front of the lens."""
    return [{"id": "1", "label": "cube", "score": 0.9, "pose": [0.0, 0.0, 770.0, 180.0, 0.0, 0.0]}]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", action="append", default=[], help="Zenoh endpoint of the cell (repeatable)")
    parser.add_argument("--prefix", default="armhand")
    parser.add_argument("--camera", default="cam0")
    parser.add_argument("--rate", type=float, default=10.0)
    args = parser.parse_args()

    config = zenoh.Config()
    if args.connect:
        config.insert_json5("connect/endpoints", json.dumps(args.connect))
    run = secrets.token_hex(6)
    with zenoh.open(config) as session:  # closed on exit, so the process never hangs
        publisher = session.declare_publisher(f"{args.prefix}/vision/{args.camera}/objects")
        seq = 0
        while True:
            image_t = time.time()  # take the picture here
            objects = detect()
            seq += 1
            message = {
                "v": 1,
                "seq": seq,
                "run": run,
                "t": time.time(),
                "camera": args.camera,
                "image_t": image_t,
                "objects": objects,
            }
            publisher.put(msgpack.packb(message))
            time.sleep(1.0 / args.rate)


if __name__ == "__main__":
    main()
