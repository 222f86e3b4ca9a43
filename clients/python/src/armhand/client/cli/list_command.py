"""`armhand list`: the services alive, the keys they declare, and the routers and sessions."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
from typing import Any

from armhand.client.admin_space import Survey, survey
from armhand.client.cli import exit_codes
from armhand.client.cli.key_watch import seconds
from armhand.client.cli.watch_session import open_watching
from armhand.client.key_messages import service_keys
from armhand.runtime import logs
from armhand.schemas import KeySpace

HELP = "services alive, their keys, routers and sessions"
DESCRIPTION = """List what is on the network of this cell (prefix).

  armhand list
  armhand list --json

Services: the liveliness tokens P/alive/<service>. Their keys: what each service's session
declared (publishers, subscribers, queryables), as a router's admin space reports it; where
no router answers (peers on one machine, or a router without `adminspace: {enabled: true}`),
the keys the key space gives that service, marked "from the key space". Routers: every
router whose admin space answers, with its listen locators and its sessions. Other
sessions: sessions that declared keys under the prefix without a service token (vision
clients, monitors, scripts). Last, this session and the nodes it is connected to.

--json prints one JSON object: {"prefix", "services": [{"name", "zid", "keys_from" ("admin
space", "key space" or null), "publishes", "subscribes", "serves"}], "routers": [{"zid",
"locators", "sessions": [{"zid", "whatami", "links", "is": service name, "this session" or
null}]}], "others": [...], "session":
{"zid", "connected": [...]}}.

Exit status: 0 (also when nothing is alive: that is an answer); 3 when the Zenoh session
cannot open."""

_KINDS = {"publisher": "publishes", "subscriber": "subscribes", "queryable": "serves"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--timeout", type=seconds, default=2.0, metavar="S",
                        help="seconds to wait for answers from the network (default %(default)s)")


def run(args: argparse.Namespace) -> int:
    logs.configure(args.log_level)
    try:
        keys = KeySpace(args.prefix)
    except ValueError as error:
        print(f"armhand list: {error}", file=sys.stderr)
        return exit_codes.USAGE
    return asyncio.run(_run(args, keys))


async def _run(args: argparse.Namespace, keys: KeySpace) -> int:
    node = await open_watching(args, keys, "list")
    if isinstance(node, int):
        return node
    try:
        alive, found = await asyncio.gather(node.alive(keys.alive("*"), timeout=args.timeout),
                                            survey(node.session, keys.prefix, timeout=args.timeout))
    finally:
        node.close()
    document = listing(keys, [key.rsplit("/", 1)[-1] for key in alive], found)
    print(json.dumps(document) if args.json else text(document))
    return exit_codes.OK


def listing(keys: KeySpace, services: list[str], found: Survey) -> dict[str, Any]:
    entries = []
    service_zids: set[str] = set()
    for name in sorted(services):
        holders = found.token_holders(keys.alive(name))
        service_zids.update(holders)
        declared: dict[str, list[str]] = {}
        for zid in holders:
            for kind, declared_keys in found.declared_by(zid).items():
                declared.setdefault(_KINDS.get(kind, kind), []).extend(declared_keys)
        if declared:
            entry: dict[str, Any] = {"name": name, "zid": holders[0] if len(holders) == 1 else holders,
                                     "keys_from": "admin space"}
            entry.update({kind: sorted(set(declared.get(kind, []))) for kind in _KINDS.values()})
        else:
            from_space = service_keys(name)
            entry = {"name": name, "zid": holders[0] if len(holders) == 1 else (holders or None),
                     "keys_from": "key space" if from_space else None}
            entry.update({kind: [f"{keys.prefix}/{k}" for k in from_space.get(kind, ())] for kind in _KINDS.values()})
        entries.append(entry)
    others = []
    declaring = {zid for d in found.declarations if d.kind != "token" for zid in d.holders}
    for zid in sorted(declaring - service_zids - {found.zid}):
        declared = found.declared_by(zid)
        others.append({"zid": zid, **{_KINDS[kind]: declared.get(kind, []) for kind in _KINDS}})
    named = {zid: entry["name"] for entry in entries for zid in _zids(entry["zid"])}
    named[found.zid] = "this session"
    return {
        "prefix": keys.prefix,
        "services": entries,
        "routers": [{"zid": r.zid, "locators": r.locators,
                     "sessions": [{"zid": s.zid, "whatami": s.whatami, "links": s.links, "is": named.get(s.zid)}
                                  for s in r.sessions]}
                    for r in found.routers],
        "others": others,
        "session": {"zid": found.zid, "connected": [{"zid": s.zid, "whatami": s.whatami} for s in found.transports]},
    }  # fmt: skip


def _zids(zid: Any) -> list[str]:
    return zid if isinstance(zid, list) else ([zid] if zid else [])


def _keys_lines(entry: dict[str, Any], indent: str) -> list[str]:
    return [f"{indent}{kind:<10} {', '.join(entry[kind])}" for kind in _KINDS.values() if entry.get(kind)]


def _short(zid: Any) -> str:
    if isinstance(zid, list):
        return ", ".join(_short(z) for z in zid)
    return "?" if not zid else str(zid)[:8]


def text(document: dict[str, Any]) -> str:
    lines = []
    services = document["services"]
    prefix = document["prefix"]
    lines.append(f"services alive under prefix {prefix!r}: {', '.join(s['name'] for s in services) or 'none'}")
    for entry in services:
        where = f"session {_short(entry['zid'])}" if entry["zid"] else "session unknown (no router admin space)"
        keys_from = f"keys from the {entry['keys_from']}" if entry["keys_from"] else "its keys unknown"
        lines.append(f"  {entry['name']}  ({where}; {keys_from})")
        lines.extend(_keys_lines(entry, "    "))
    routers = document["routers"]
    if routers:
        lines.append("routers:")
        for router in routers:
            lines.append(f"  {router['zid']}  listening on {', '.join(router['locators']) or '-'}")
            for session in router["sessions"]:
                links = f"  ({'; '.join(session['links'])})" if session["links"] else ""
                who = f"  {session['is']}" if session["is"] else ""
                lines.append(f"    {session['whatami']:<6} {session['zid']}{who}{links}")
    else:
        lines.append("routers: none answers on the admin space (none reachable, or its adminspace is not enabled)")
    if document["others"]:
        lines.append(f"other sessions declaring keys under {prefix!r}:")
        for other in document["others"]:
            lines.append(f"  session {_short(other['zid'])}")
            lines.extend(_keys_lines(other, "    "))
    session = document["session"]
    connected = ", ".join(f"{s['whatami']} {_short(s['zid'])}" for s in session["connected"]) or "nothing"
    lines.append(f"this session {session['zid']}: connected to {connected}")
    return "\n".join(lines)
