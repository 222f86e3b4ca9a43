"""Who the caller is: the identity the router authenticated, as the identity keys carry it.

Server side: a device server's command queryables run each handler with `CALLER` set to
the identity chunk of the key the query arrived on (`P/<device>/cmd/as/<identity>`), or
None for the plain `P/<device>/cmd` (anonymous). The router's ACL lets a subject send only
on its own identity key, so the chunk is as trustworthy as the router's authentication.

Client side: a process finds its own identity in its Zenoh config (the user name of
user/password authentication, else the CN of its mTLS client certificate), and
`config_is_secured` tells a server whether its router authenticates at all (then
anonymous callers may only stop and read: `require_identity`)."""

from __future__ import annotations

import base64
import contextvars
import json
import os
import ssl
import tempfile
from typing import Any

import zenoh

from armhand.schemas.keys import check_identity

ENV = "ARMHAND_IDENTITY"

# The caller of the request being handled (None: anonymous, the plain key). Each query
# runs in its own task, so each sees its own value.
CALLER: contextvars.ContextVar[str | None] = contextvars.ContextVar("armhand_caller", default=None)


def caller() -> str | None:
    """The identity of the caller of the request being handled now (None: anonymous)."""
    return CALLER.get()


def display(identity: str | None, client: str) -> str:
    """How messages name a lease holder: `alice/run-1`, or `run-1` without an identity."""
    return client if identity is None else f"{identity}/{client}"


# -- from a Zenoh config ---------------------------------------------------------------------


def _value(config: zenoh.Config, path: str) -> Any:
    try:
        return json.loads(config.get_json(path))
    except Exception:  # the path does not exist in this zenoh version's config: not set
        return None


def config_is_secured(config: zenoh.Config) -> bool:
    """Whether this config authenticates to its router: mTLS on, or a user/password set."""
    return _value(config, "transport/link/tls/enable_mtls") is True or bool(
        _value(config, "transport/auth/usrpwd/user")
    )


def identity_from_config(config: zenoh.Config) -> str | None:
    """The identity the router will see for a session opened with `config`: the usrpwd user,
    else the CN of transport/link/tls/connect_certificate when mTLS is on, else None.
    ValueError when the certificate cannot be read or its CN is not a usable identity."""
    user = _value(config, "transport/auth/usrpwd/user")
    if user:
        return check_identity(str(user))
    if _value(config, "transport/link/tls/enable_mtls") is not True:
        return None
    path = _value(config, "transport/link/tls/connect_certificate")
    if path:
        return check_identity(common_name(str(path)))
    inline = _value(config, "transport/link/tls/connect_certificate_base64")
    if inline:
        return check_identity(_common_name_of_pem(base64.b64decode(inline)))
    return None


def common_name(certificate_path: str) -> str:
    """The subject CN of a PEM certificate file."""
    try:
        decoded = ssl._ssl._test_decode_cert(certificate_path)  # type: ignore[attr-defined]
    except (OSError, ssl.SSLError) as error:
        raise ValueError(f"cannot read the client certificate {certificate_path}: {error}") from None
    for rdn in decoded.get("subject", ()):
        for name, value in rdn:
            if name == "commonName":
                return str(value)
    raise ValueError(f"the client certificate {certificate_path} has no CN, so no identity; give --identity")


def _common_name_of_pem(pem: bytes) -> str:
    # The stdlib decodes certificates from files only.
    with tempfile.NamedTemporaryFile(suffix=".pem") as f:
        f.write(pem)
        f.flush()
        return common_name(f.name)


def resolve(explicit: str | None, config: zenoh.Config) -> str | None:
    """The identity to act under: `explicit`, else env ARMHAND_IDENTITY, else the config's."""
    chosen = explicit or os.environ.get(ENV) or None
    if chosen:
        return check_identity(chosen)
    return identity_from_config(config)
