"""What Zenoh's admin space tells about the network (eclipse-zenoh 1.10), for `armhand list`.

Keys read, all under `@/<zid>/`, JSON payloads:
  router                                 a router's locators and its sessions (peer zid,
                                         whatami, links); only where the router's config
                                         has `adminspace: {enabled: true}` (deploy/router.json5)
  router/{publisher,subscriber,queryable,token}/<key>
                                         what is declared on <key>, and by whom (zids under
                                         routers / peers / clients)
  session/transport/unicast/<zid>        this session's own transports: answered by every
                                         session about itself, admin space enabled or not
`@` chunks are hermetic (`P/**` never matches them), so each is asked for by name."""

from __future__ import annotations

import asyncio
import json
from dataclasses import dataclass, field
from typing import Any

import zenoh

from armhand.runtime.get_replies import all_replies

DECLARATION_KINDS = ("publisher", "subscriber", "queryable", "token")


@dataclass
class Session:
    zid: str
    whatami: str
    links: list[str] = field(default_factory=list)  # "src -> dst"


@dataclass
class Router:
    zid: str
    locators: list[str]
    sessions: list[Session]


@dataclass
class Declaration:
    kind: str  # one of DECLARATION_KINDS
    key: str
    holders: list[str]  # zids of the sessions that declared it (the answering router left out)


@dataclass
class Survey:
    zid: str  # this session's
    transports: list[Session]  # the nodes this session talks to directly
    routers: list[Router]
    declarations: list[Declaration]

    def declared_by(self, zid: str) -> dict[str, list[str]]:
        """Keys `zid` declared, by kind (tokens left out: they are its presence, not its keys)."""
        found: dict[str, list[str]] = {}
        for declaration in self.declarations:
            if zid in declaration.holders and declaration.kind != "token":
                found.setdefault(declaration.kind, [])
                if declaration.key not in found[declaration.kind]:
                    found[declaration.kind].append(declaration.key)
        return {kind: sorted(keys) for kind, keys in found.items()}

    def token_holders(self, key: str) -> list[str]:
        return sorted({z for d in self.declarations if d.kind == "token" and d.key == key for z in d.holders})


async def _get_all(session: zenoh.Session, selector: str, timeout: float) -> list[tuple[str, bytes]]:
    """Every ok reply (key, payload) to a get on `selector`; errors and silence give none."""
    replies = await all_replies(lambda handler: session.get(selector, handler, timeout=timeout,
                                                            consolidation=zenoh.ConsolidationMode.NONE), timeout)
    return [(reply.key, reply.payload) for reply in replies if reply.ok]


def _json(payload: bytes) -> Any:
    try:
        return json.loads(payload)
    except ValueError:  # e.g. the linkstate graphs, in Graphviz text
        return None


def _session(entry: dict[str, Any]) -> Session:
    links = [f"{link.get('src')} -> {link.get('dst')}" for link in entry.get("links") or [] if isinstance(link, dict)]
    return Session(str(entry.get("peer") or entry.get("zid") or "?"), str(entry.get("whatami") or "?"), links)


def _router(key: str, document: Any) -> Router | None:
    if not isinstance(document, dict):
        return None
    sessions = [_session(s) for s in document.get("sessions") or [] if isinstance(s, dict)]
    return Router(key.split("/")[1], [str(x) for x in document.get("locators") or []], sessions)


def _declaration(key: str, document: Any) -> Declaration | None:
    # @/<router zid>/router/<kind>/<key...>
    parts = key.split("/", 4)
    if len(parts) < 5 or parts[3] not in DECLARATION_KINDS or not isinstance(document, dict):
        return None
    answering = parts[1]
    holders = [str(z) for group in ("peers", "clients", "routers") for z in document.get(group) or []]
    return Declaration(parts[3], parts[4], sorted({z for z in holders if z != answering}))


async def survey(session: zenoh.Session, prefix: str, timeout: float = 2.0) -> Survey:
    """The routers, the declarations under `prefix`, and this session's own transports."""
    me = str(session.info.zid())
    routers_replies, declaration_replies, transport_replies = await asyncio.gather(
        _get_all(session, "@/*/router", timeout),
        _get_all(session, f"@/*/router/*/{prefix}/**", timeout),
        _get_all(session, f"@/{me}/session/transport/unicast/*", timeout),
    )
    routers = [r for key, payload in routers_replies if (r := _router(key, _json(payload))) is not None]
    declarations = [d for key, payload in declaration_replies
                    if (d := _declaration(key, _json(payload))) is not None]
    transports = []
    for _key, payload in transport_replies:
        document = _json(payload)
        if isinstance(document, dict):
            transports.append(Session(str(document.get("zid", "?")), str(document.get("whatami", "?"))))
    return Survey(me, sorted(transports, key=lambda s: s.zid), sorted(routers, key=lambda r: r.zid),
                  declarations)
