"""`armhand router`: a Zenoh router (the Python session in router mode) from a json5 config.

Zenoh 1.9+ peers do not relay for one another, so hosts on different subnets, and untrusted
hosts that must pass an access-control list, meet through a router. This command is that
router for labs that have no `zenohd` binary (the Python package does not ship it); the same
deploy/router.json5 also runs under the official `zenohd -c`. zenohd plugins (REST,
storages) are not available here."""

from __future__ import annotations

import argparse
import json
import os
import signal
import stat
import sys
import threading
from pathlib import Path

import zenoh

from armhand.client.cli import exit_codes
from armhand.runtime.zenoh_config import config_from_args

HELP = "run a Zenoh router from a json5 config"
DESCRIPTION = """Run a Zenoh router until Ctrl-C / SIGTERM.

  armhand router --zenoh-config deploy/router.json5
  armhand router --zenoh-config deploy/security/router-mtls-acl.json5
  armhand router --listen tcp/0.0.0.0:7447          (no file: router on the given endpoints)

The mode is always router (a file saying otherwise is overridden, with a warning). --listen,
--connect and --no-multicast-scouting replace the file's values. Without a file (nor
ZENOH_CONFIG) its admin space is readable (as in deploy/router.json5), so `armhand list`
shows it and its sessions. Prints the endpoints it listens on (as the router's admin space
reports them), then the hosts as they come and go.

--json: JSON lines instead: {"zid", "mode": "router", "locators"} once listening, then
{"event": "joined" | "left", "whatami", "zid"} per host, {"event": "ready"} and, at the
end, {"event": "closed"}.

With user/password authentication (transport/auth/usrpwd/dictionary_file) it refuses to
start while the dictionary holds an empty or placeholder password (the template
deploy/security/users.txt ships "change-me-..." ones) or is readable by group or others."""

DEFAULT_LISTEN = "tcp/0.0.0.0:7447"
# Placeholders of the shipped templates (deploy/security/users.txt, the usrpwd.json5 files).
TEMPLATE_MARKERS = ("change-me", "changeme")
READ_ONLY_ADMIN_SPACE = '{"enabled": true, "permissions": {"read": true, "write": false}}'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quiet", action="store_true", help="do not print hosts connecting and leaving")
    parser.add_argument("--json", action="store_true", help="print JSON lines (start, hosts, end)")


def _build(args: argparse.Namespace) -> zenoh.Config:
    config = config_from_args(args)
    mode = json.loads(config.get_json("mode") or "null")
    if args.zenoh_mode not in (None, "router"):
        raise ValueError(f"--zenoh-mode {args.zenoh_mode}: this command only runs a router")
    if args.zenoh_config and mode not in (None, "router"):
        print(f"armhand router: {args.zenoh_config} says mode {mode!r}; running as router", file=sys.stderr)
    config.insert_json5("mode", '"router"')
    if not json.loads(config.get_json("listen/endpoints") or "[]"):
        config.insert_json5("listen/endpoints", json.dumps([DEFAULT_LISTEN]))
    if not args.zenoh_config and not os.environ.get(zenoh.Config.DEFAULT_CONFIG_PATH_ENV):
        # A file (--zenoh-config or ZENOH_CONFIG) decides for itself; the deploy files enable it, read-only.
        config.insert_json5("adminspace", READ_ONLY_ADMIN_SPACE)
    check_passwords(config)
    return config


def _placeholder(password: str) -> bool:
    return not password.strip() or any(marker in password.lower() for marker in TEMPLATE_MARKERS)


def check_passwords(config: zenoh.Config) -> None:
    """ValueError unless the user/password secrets are real and private: every password of the
    dictionary file set and not a template placeholder, the file readable by its owner only,
    and the router's own login (used to reach another router), if any, not a placeholder."""
    usrpwd = json.loads(config.get_json("transport/auth/usrpwd") or "null") or {}
    own = usrpwd.get("password")
    if usrpwd.get("user") and (own is None or _placeholder(own)):
        raise ValueError("transport/auth/usrpwd/password (this router's own login) is empty or a template "
                         "placeholder: set a real one, or remove user/password if the router connects to no other")
    if not usrpwd.get("dictionary_file"):
        return
    path = Path(usrpwd["dictionary_file"])
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
        lines = path.read_text().splitlines()
    except OSError as error:
        raise ValueError(f"cannot read the password dictionary {path}: {error.strerror}") from None
    if mode & 0o077:
        raise ValueError(f"the password dictionary {path} is mode {mode:04o}, open to group or others: "
                         f"make it readable by the router's user only (chmod 600 {path})")
    weak = [line.split(":", 1)[0] for line in lines
            if line.strip() and (":" not in line or _placeholder(line.split(":", 1)[1]))]
    if weak:
        raise ValueError(f"the password dictionary {path} has an empty or placeholder password for "
                         f"{', '.join(weak)}: give each user a real password (and the same in its usrpwd.json5)")
    if not any(line.strip() for line in lines):
        raise ValueError(f"the password dictionary {path} is empty: nobody could log in")


def _locators(session: zenoh.Session, config: zenoh.Config) -> list[str]:
    """What the router really listens on (port 0 resolved, 0.0.0.0 expanded), from its own
    admin space; the configured endpoints when the admin space is disabled."""
    zid = session.info.zid()
    try:
        for reply in session.get(f"@/{zid}/router", timeout=2.0):
            if reply.ok is not None:
                return list(json.loads(reply.ok.payload.to_string()).get("locators", []))
    except zenoh.ZError:
        pass
    return list(json.loads(config.get_json("listen/endpoints") or "[]"))


def run(args: argparse.Namespace) -> int:
    # Zenoh's own warnings are the router's diagnostics (a refused certificate, a failed login
    # shows up only there), so they are on unless --log-level error; RUST_LOG overrides.
    zenoh.init_log_from_env_or({"debug": "debug", "error": "error"}.get(args.log_level, "warn"))
    try:
        config = _build(args)
    except (ValueError, zenoh.ZError) as error:
        print(f"armhand router: {error}", file=sys.stderr)
        return exit_codes.USAGE
    stop = threading.Event()
    # Handlers go in before the session opens, so a SIGTERM during start-up still closes it.
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        session = zenoh.open(config)
    except zenoh.ZError as error:
        print(f"armhand router: cannot start: {error}", file=sys.stderr)
        return exit_codes.REFUSED
    listener = None
    as_json = args.json
    try:
        locators = _locators(session, config)
        if as_json:
            _line({"zid": str(session.info.zid()), "mode": "router", "locators": locators})
        else:
            print(f"router {session.info.zid()} listening on:", flush=True)
            for locator in locators:
                print(f"  {locator}", flush=True)
        if not args.quiet:
            # A transport listener shows hosts joining and leaving (lease expiry included),
            # which is the first thing to look at when a host "cannot see the cell".
            def on_transport(event) -> None:
                what = "joined" if event.kind == zenoh.SampleKind.PUT else "left"
                if as_json:
                    _line({"event": what, "whatami": str(event.transport.whatami), "zid": str(event.transport.zid)})
                else:
                    print(f"{what}: {event.transport.whatami} {event.transport.zid}", flush=True)

            listener = _transport_listener(session, on_transport)
        if as_json:
            _line({"event": "ready"})
        else:
            print("ready (Ctrl-C stops)", flush=True)
        while not stop.wait(0.5):
            pass
        if listener is not None:
            listener.undeclare()
        return exit_codes.OK
    finally:
        session.close()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if as_json:
            _line({"event": "closed"})
        else:
            print("router closed", flush=True)


def _line(document: dict) -> None:
    print(json.dumps(document), flush=True)


def _transport_listener(session: zenoh.Session, callback):
    """The transport-events listener, when this zenoh build has it (it is marked unstable)."""
    declare = getattr(session.info, "declare_transport_events_listener", None)
    if declare is None:
        return None
    try:
        return declare(callback)
    except (TypeError, zenoh.ZError):
        return None
