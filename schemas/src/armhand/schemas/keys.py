"""The Zenoh key space (`P/arm/...`, `P/hand/...`, `P/kin/...`, `P/coord/...`, `P/vision/...`,
`P/alive/<service>`), built from a configurable prefix P.

Contract extension, identity keys: a caller the router authenticated (certificate CN under
mTLS, user name under user/password) sends its arm and hand commands on
`P/<device>/cmd/as/<identity>` (same payloads and replies as `P/<device>/cmd`) and declares
its motion-lease token on `P/lease/<identity>/<client>`. The router's ACL lets only that
subject use keys carrying its identity, so the device server can take the caller's
identity from the key a request arrived on. The plain `P/<device>/cmd` and
`P/lease/<client>` stay for anonymous (unsecured, single-machine) use. `<identity>` is one
key chunk matching IDENTITY_PATTERN."""

from __future__ import annotations

import re
from dataclasses import dataclass

DEFAULT_PREFIX = "armhand"
_CHUNK = re.compile(r"^[A-Za-z0-9_.-]+$")
SERVICES = ("arm", "hand", "kin", "coord")
KIN_QUERIES = ("arm/fk", "arm/ik", "arm/duration", "hand/fk", "hand/ik", "system/fk")
# Devices whose commands have identity keys (the coordinator acts under its own identity).
IDENTITY_DEVICES = ("arm", "hand")
IDENTITY_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
_IDENTITY = re.compile(IDENTITY_PATTERN)
_IDENTITY_MAX = 64


def check_identity(identity: str) -> str:
    """`identity` if it is a usable identity chunk, else ValueError saying why."""
    if not isinstance(identity, str) or not identity:
        raise ValueError(f"identity {identity!r} is empty; an identity is a certificate CN or a user name")
    if len(identity) > _IDENTITY_MAX or not _IDENTITY.match(identity):
        raise ValueError(
            f"identity {identity!r} is not one key chunk: it must start with a letter or digit and hold only "
            f"letters, digits, '_', '.', '-' (at most {_IDENTITY_MAX}); an identity is the certificate CN or "
            "user name the router authenticates"
        )
    return identity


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

    def device_key(self, device: str, part: str) -> str:
        """`P/<device>/<part>` for a device's `state`, `cmd` or `event` key."""
        if part not in ("state", "cmd", "event"):
            raise ValueError(f"a device key is state, cmd or event, not {part!r}")
        if not re.fullmatch(r"[a-z][a-z0-9_]*", device):
            raise ValueError(f"device {device!r} is not a device name (lower-case letters, digits, '_')")
        return self._k(device, part)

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

    def cmd_as(self, device: str, identity: str) -> str:
        """`P/<device>/cmd/as/<identity>`: commands sent under an authenticated identity.
        identity "*" gives the key expression a server declares for all of them."""
        if device not in IDENTITY_DEVICES:
            raise ValueError(f"no identity keys for {device!r}; devices with them: {', '.join(IDENTITY_DEVICES)}")
        return self._k(device, "cmd", "as", identity if identity == "*" else check_identity(identity))

    def lease_of(self, identity: str, client: str = "*") -> str:
        """`P/lease/<identity>/<client>`: the lease token of `client` under `identity`."""
        return self._k("lease", identity if identity == "*" else check_identity(identity), client)

    @property
    def everything(self) -> str:
        return self._k("**")
