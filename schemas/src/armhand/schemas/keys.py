"""The Zenoh key space (system.md section 2), built from a configurable prefix."""

from __future__ import annotations

import re
from dataclasses import dataclass

DEFAULT_PREFIX = "armhand"
_CHUNK = re.compile(r"^[A-Za-z0-9_.-]+$")
SERVICES = ("arm", "hand", "kin", "coord")
KIN_QUERIES = ("arm/fk", "arm/ik", "arm/duration", "hand/fk", "hand/ik", "system/fk")


@dataclass(frozen=True)
class KeySpace:
    prefix: str = DEFAULT_PREFIX

    def __post_init__(self) -> None:
        chunks = self.prefix.split("/")
        if not all(_CHUNK.match(c) for c in chunks):
            raise ValueError(
                f"prefix {self.prefix!r} is not a plain key expression; use chunks of letters, digits, '_', '-', '.'"
            )

    def _k(self, *parts: str) -> str:
        return "/".join((self.prefix, *parts))

    @property
    def arm_state(self) -> str:
        return self._k("arm", "state")

    @property
    def arm_cmd(self) -> str:
        return self._k("arm", "cmd")

    @property
    def arm_event(self) -> str:
        return self._k("arm", "event")

    @property
    def hand_state(self) -> str:
        return self._k("hand", "state")

    @property
    def hand_cmd(self) -> str:
        return self._k("hand", "cmd")

    @property
    def hand_event(self) -> str:
        return self._k("hand", "event")

    @property
    def coord_cmd(self) -> str:
        return self._k("coord", "cmd")

    @property
    def coord_state(self) -> str:
        return self._k("coord", "state")

    @property
    def coord_event(self) -> str:
        return self._k("coord", "event")

    def kin(self, query: str) -> str:
        if query not in KIN_QUERIES:
            raise ValueError(f"unknown kinematics query {query!r}; one of {', '.join(KIN_QUERIES)}")
        return self._k("kin", query)

    def vision_objects(self, camera: str = "*") -> str:
        return self._k("vision", camera, "objects")

    def vision_image(self, camera: str = "*") -> str:
        return self._k("vision", camera, "image")

    @property
    def vision_all(self) -> str:
        return self._k("vision", "**")

    def alive(self, service: str = "*") -> str:
        return self._k("alive", service)

    def lease(self, client: str = "*") -> str:
        return self._k("lease", client)

    @property
    def everything(self) -> str:
        return self._k("**")
