"""Export the wire contract as JSON Schema files for non-Python clients.

``python -m armhand.schemas.export [DIR]`` writes one file per message family into DIR
(default: the repository's schemas/json). A test fails when the committed files are stale."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import msgspec

from armhand.schemas import arm, coord, events, hand, kin, vision
from armhand.schemas.common import Refusal


def _replies(commands: tuple[Any, ...]) -> tuple[Any, ...]:
    """Every reply struct the commands name, once each, in command order."""
    return tuple(dict.fromkeys(c.reply for c in commands))


FAMILIES: dict[str, tuple[Any, ...]] = {
    "arm_command": (arm.ArmCommand,),
    "arm_state": (arm.ArmState,),
    "arm_replies": _replies(arm.ARM_COMMANDS),
    "hand_command": (hand.HandCommand,),
    "hand_state": (hand.HandState,),
    "hand_replies": _replies(hand.HAND_COMMANDS),
    "kin_requests": (kin.ArmFkRequest, kin.ArmIkRequest, kin.ArmDurationRequest,
                     kin.HandFkRequest, kin.HandIkRequest, kin.SystemFkRequest),
    "kin_replies": (kin.ArmFkReply, kin.ArmIkReply, kin.ArmDurationReply,
                    kin.HandFkReply, kin.HandIkReply, kin.SystemFkReply),
    "coord_command": (coord.CoordCommand,),
    "coord_state": (coord.CoordState,),
    "coord_replies": _replies(coord.COORD_COMMANDS),
    "sequence": (coord.Sequence,),
    "event": (events.Event,),
    "vision_objects": (vision.VisionObjects,),
    "vision_image": (vision.VisionImage,),
    "refusal": (Refusal,),
}  # fmt: skip


def schema_documents() -> dict[str, str]:
    documents = {}
    for family, types in FAMILIES.items():
        refs, components = msgspec.json.schema_components(types, ref_template="#/$defs/{name}")
        document = {
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": f"armhand {family}",
            "description": "MessagePack on the wire; this JSON Schema describes the same maps.",
            "anyOf" if len(refs) > 1 else "allOf": list(refs),
            "$defs": components,
        }
        documents[f"{family}.json"] = json.dumps(document, indent=2, sort_keys=True) + "\n"
    return documents


def default_dir() -> Path:
    return Path(__file__).resolve().parents[3] / "json"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else default_dir()
    out.mkdir(parents=True, exist_ok=True)
    for name, text in schema_documents().items():
        (out / name).write_text(text)
    print(f"wrote {len(FAMILIES)} JSON Schema files to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
