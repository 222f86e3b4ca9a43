"""The network side: the Zenoh path to the router (session info), the services alive
(P/alive/*), what their states say, and the stamps the clock check uses.

Read-only: the doctor subscribes and asks for liveliness tokens; it sends no command."""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from typing import Any

import msgspec
import zenoh

from armhand.client.doctor.clocks import Stamps
from armhand.client.doctor.findings import Finding
from armhand.runtime import Node
from armhand.schemas import KeySpace, decode_plain

__all__ = ["SERVICES", "check_network"]

SERVICES = ("arm", "hand", "kin", "coord")
_STATE_SERVICES = ("arm", "hand", "coord")
# Enough stamps for the least delay to be a near-idle one: the hand publishes ~90 states a
# second, the arm ~27, the coordinator 5.
_WANT_STAMPS = {"arm": 30, "hand": 30, "coord": 5}
_DISCOVERY_S = 1.0  # a peer session finds a router or peers by scouting shortly after opening
_DISCOVERY_POLL_S = 0.05


def _setting(config: zenoh.Config, key: str) -> Any:
    with contextlib.suppress(zenoh.ZError, ValueError):
        return json.loads(config.get_json(key) or "null")
    return None


async def _zenoh_path(node: Node, config: zenoh.Config) -> Finding:
    info = node.session.info
    loop = asyncio.get_running_loop()
    deadline = loop.time() + _DISCOVERY_S
    while True:
        routers = [str(z) for z in info.routers_zid()]
        peers = [str(z) for z in info.peers_zid()]
        if routers or loop.time() >= deadline:
            break
        await asyncio.sleep(_DISCOVERY_POLL_S)
    mode = _setting(config, "mode") or "peer"
    endpoints = _setting(config, "connect/endpoints") or []
    details = {"zid": str(info.zid()), "mode": mode, "routers": routers, "peers": peers, "connect": endpoints}
    head = f"session {str(info.zid())[:8]} ({mode})"
    if routers:
        return Finding("zenoh", "router", "ok", f"{head} reaches router {', '.join(z[:8] for z in routers)}"
                       + (f" via {', '.join(endpoints)}" if endpoints else " (found by scouting)")
                       + (f"; {len(peers)} peer(s) directly" if peers else ""), details)
    if peers:
        return Finding("zenoh", "router", "note", f"{head} reaches no router, {len(peers)} peer(s) directly: fine on "
                       "one machine; a lab's hosts meet through its router (--connect tcp/<router>:7447 or the "
                       "lab's --zenoh-config)", details)
    return Finding("zenoh", "router", "problem", f"{head} reaches no router and no peer"
                   + (f" (tried {', '.join(endpoints)})" if endpoints else "")
                   + ": start the router (`armhand router`, or `armhand up`), or point --connect at it "
                   "(tcp/<router>:7447) or --zenoh-config at this host's lab config", details)


def _state_finding(service: str, message: dict[str, Any], runs: set[str]) -> Finding:
    details = {"run": sorted(runs), "connected": message.get("connected"), "fault": message.get("fault")}
    if len(runs) > 1:
        return Finding("services", f"{service} state", "problem", f"{len(runs)} different {service} servers publish "
                       f"under this prefix (runs {', '.join(sorted(runs))}): stop all but one", details)
    if service == "coord":
        reason = f" ({message['reason']})" if message.get("reason") else ""
        return Finding("services", "coord state", "ok", f"{message.get('state', '?')}{reason}", details)
    if not message.get("connected"):
        why = message.get("fault") or "its serial port does not answer"
        return Finding("services", f"{service} state", "problem", f"the {service} server runs but is not connected "
                       f"to its controller: {why} (check the cable, the power and its --port)", details)
    if message.get("fault"):
        return Finding("services", f"{service} state", "problem", f"connected, with a line fault: {message['fault']}",
                       details)
    alarm = message.get("alarm")
    if alarm:
        return Finding("services", f"{service} state", "note", f"connected; alarm {alarm.get('no')} pending: "
                       f"{alarm.get('message')} (clear the cause, then `armhand arm reset`)", details)
    return Finding("services", f"{service} state", "ok", "connected, no fault", details)


async def _gather_states(node: Node, timeout: float, expect: tuple[str, ...]
                         ) -> tuple[list[str], dict[str, dict[str, Any]], Stamps]:
    """The alive services, the latest state of each publisher, and the stamps, collected until
    every expected service is alive and every alive state publisher has sent enough, or
    `timeout` runs out. Tokens are watched, not asked for once: a session just opened learns
    the others' declarations a moment later."""
    keys: KeySpace = node.keys
    loop = asyncio.get_running_loop()
    arrivals: list[tuple[float, str, bytes]] = []
    woken = asyncio.Event()
    alive: set[str] = set()

    def on_alive(key: str, present: bool) -> None:  # on the loop
        service = key.rsplit("/", 1)[-1]
        if present:
            alive.add(service)
        else:
            alive.discard(service)
        woken.set()

    def on_sample(sample: zenoh.Sample) -> None:  # Zenoh thread: stamp the arrival here, not on the loop
        arrivals.append((time.time(), str(sample.key_expr), sample.payload.to_bytes()))
        with contextlib.suppress(RuntimeError):  # the loop closed while a late sample came
            loop.call_soon_threadsafe(woken.set)

    subscribers = [node.session.declare_subscriber(key, zenoh.handlers.Callback(on_sample, indirect=False))
                   for key in (keys.arm_state, keys.hand_state, keys.coord_state)]
    latest: dict[str, dict[str, Any]] = {}
    stamps = Stamps()
    watcher = node.watch_alive(keys.alive("*"), on_alive)
    try:
        deadline = loop.time() + timeout
        taken = 0
        while True:
            for arrived, key, payload in arrivals[taken:]:
                service = key.split("/")[-2]
                try:
                    message = decode_plain(payload)
                    stamps.add(service, str(message.get("run", "")), arrived, float(message["t"]))
                except (msgspec.DecodeError, KeyError, TypeError, ValueError, AttributeError):
                    continue  # not a stamped state: nothing to learn from it
                latest[service] = message
            taken = len(arrivals)
            enough = all(stamps.count(s) >= _WANT_STAMPS[s] for s in _STATE_SERVICES if s in alive)
            if (enough and alive.issuperset(expect) and alive) or loop.time() >= deadline:
                break
            woken.clear()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(max(0.0, deadline - loop.time())):
                    await woken.wait()
    finally:
        for subscriber in [*subscribers, watcher]:
            with contextlib.suppress(zenoh.ZError):
                subscriber.undeclare()
    return sorted(alive), latest, stamps


async def check_network(node: Node, config: zenoh.Config, *, expect: tuple[str, ...], timeout: float
                        ) -> tuple[list[Finding], Stamps, set[str]]:
    """Findings, the stamps for the clock check, and the device services whose latest state
    says connected."""
    findings = [await _zenoh_path(node, config)]
    alive, latest, stamps = await _gather_states(node, timeout, expect)
    missing = [s for s in expect if s not in alive]
    extra = [s for s in alive if s not in expect]
    prefix = node.keys.prefix
    if alive:
        findings.append(Finding("services", "alive", "problem" if missing else "ok",
                                f"{', '.join(alive)} alive under prefix {prefix!r}"
                                + (f"; not alive: {', '.join(missing)}" if missing else ""),
                                {"alive": alive, "missing": missing, "prefix": prefix}))
    else:
        findings.append(Finding("services", "alive", "problem",
                                f"no service is alive under prefix {prefix!r} (expected {', '.join(expect)}): "
                                "start them (`armhand up`, or `armhand serve <service>` on each PC), or give "
                                "the cell's --prefix", {"alive": [], "missing": missing, "prefix": prefix}))
    for service in missing if alive else ():  # with nothing alive, the line above says it all
        findings.append(Finding("services", service, "problem", f"not alive: start `armhand serve {service}` on its "
                                "PC (or `armhand up`); if it runs, it is on another prefix or another network"))
    for service in _STATE_SERVICES:
        if service in latest:
            findings.append(_state_finding(service, latest[service], stamps.runs.get(service, set())))
            if service not in alive:
                findings.append(Finding("services", f"{service} token", "note", f"a {service} state arrives, but no "
                                        f"P/alive/{service} token: clients that wait for it will not see the service"))
        elif service in alive:
            findings.append(Finding("services", f"{service} state", "problem",
                                    f"alive but no state arrived within {timeout:g} s"))
    if extra:
        findings.append(Finding("services", "others", "ok", f"also alive: {', '.join(extra)}"))
    connected = {s for s in ("arm", "hand") if latest.get(s, {}).get("connected")}
    return findings, stamps, connected
