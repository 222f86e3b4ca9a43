"""Zenoh session configuration from the command-line flags every armhand command takes.

Every process (commands and services) builds its Zenoh config here. Where it starts from:
--zenoh-config FILE (`-`: the json5 on standard input), else the file named by the
environment variable ZENOH_CONFIG (zenoh's own convention, `zenoh.Config.from_env()`), else
zenoh's defaults. The flags (--connect, --listen, --zenoh-mode, --no-multicast-scouting) are
applied on top of whichever it is: a flag wins over the file."""

from __future__ import annotations

import argparse
import json
import os
import tomllib
from pathlib import Path
from typing import Any

import zenoh

from armhand.runtime.file_arguments import is_stdin, read_stdin
from armhand.runtime.identity import ENV as IDENTITY_ENV
from armhand.runtime.identity import config_is_secured, resolve
from armhand.schemas import DEFAULT_PREFIX, KeySpace

CONFIG_ENV = "ZENOH_CONFIG"  # zenoh.Config.DEFAULT_CONFIG_PATH_ENV: the variable from_env() and zenoh's tools read


def add_arguments(parser: argparse.ArgumentParser, *, with_defaults: bool = True) -> None:
    """The flags every armhand command takes. A command's sub-commands get them again with
    `with_defaults=False`, so `armhand kin fk ... --connect X` works and a flag given before
    the sub-command is not reset by the sub-parser's default."""

    def default(value: Any) -> Any:
        return value if with_defaults else argparse.SUPPRESS

    group = parser.add_argument_group("network (Zenoh)")
    group.add_argument("--prefix", default=default(os.environ.get("ARMHAND_PREFIX", DEFAULT_PREFIX)),
                       help="key prefix of this cell (default armhand; env ARMHAND_PREFIX)")
    group.add_argument("--connect", action="append", default=default([]), metavar="ENDPOINT",
                       help="Zenoh endpoint to connect to, e.g. tcp/192.168.1.10:7447 (repeatable)")
    group.add_argument("--listen", action="append", default=default([]), metavar="ENDPOINT",
                       help="Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable)")
    group.add_argument("--no-multicast-scouting", action="store_true", default=default(False),
                       help="do not discover peers by UDP multicast (use with --connect/--listen)")
    group.add_argument("--zenoh-config", type=Path, metavar="FILE", default=default(None),
                       help=f"Zenoh json5 config file, - for standard input (default: env {CONFIG_ENV}, else "
                            "zenoh's defaults); the flags above are applied on top of it")
    group.add_argument("--zenoh-mode", choices=("peer", "client", "router"), default=default(None),
                       help="Zenoh mode (default: the config file's, else peer)")
    group.add_argument("--identity", metavar="NAME", default=default(os.environ.get(IDENTITY_ENV) or None),
                       help="act under this identity: commands go to P/<device>/cmd/as/NAME and lease tokens to "
                            "P/lease/NAME/<id> (default: env ARMHAND_IDENTITY, else the user name or certificate "
                            "CN of the Zenoh config; none: anonymous). The router's ACL decides whether it is yours")
    parser.add_argument("--config", type=Path, metavar="FILE", default=default(None),
                        help="TOML service settings (- for standard input)")
    parser.add_argument("--log-level", choices=("debug", "info", "warning", "error"), default=default("info"),
                        help="log level (default info)")


def build_config(
    *,
    connect: list[str] | tuple[str, ...] = (),
    listen: list[str] | tuple[str, ...] = (),
    multicast_scouting: bool = True,
    config_file: Path | None = None,
    mode: str | None = None,
) -> zenoh.Config:
    config = base_config(config_file)
    if mode:
        config.insert_json5("mode", json.dumps(mode))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if not multicast_scouting:
        config.insert_json5("scouting/multicast/enabled", "false")
    return config


def base_config(config_file: Path | str | None) -> zenoh.Config:
    """The config the flags are applied to: the file (`-`: standard input), else the one
    ZENOH_CONFIG names, else zenoh's defaults."""
    if is_stdin(config_file):
        return zenoh.Config.from_json5(read_stdin())
    if config_file:
        return zenoh.Config.from_file(str(config_file))
    if os.environ.get(CONFIG_ENV):
        return zenoh.Config.from_env()
    return zenoh.Config()


def config_from_args(args: argparse.Namespace) -> zenoh.Config:
    return build_config(
        connect=args.connect,
        listen=args.listen,
        multicast_scouting=not args.no_multicast_scouting,
        config_file=args.zenoh_config,
        mode=args.zenoh_mode,
    )


def keys_from_args(args: argparse.Namespace) -> KeySpace:
    return KeySpace(args.prefix)


def settings_from_args(args: argparse.Namespace, section: str) -> dict[str, Any]:
    """The `[section]` table of the --config TOML file, `-` standard input (empty when there is none)."""
    if not getattr(args, "config", None):
        return {}
    if is_stdin(args.config):
        document = tomllib.loads(read_stdin())
    else:
        with open(args.config, "rb") as f:
            document = tomllib.load(f)
    table = document.get(section, {})
    if not isinstance(table, dict):
        raise ValueError(f"{args.config}: [{section}] must be a table")
    return table


def device_port(args: argparse.Namespace, settings: dict[str, Any], section: str) -> str:
    """A device server's serial port: --port, else `port` in the `[section]` table of --config;
    ValueError saying where to give it when neither does."""
    port = getattr(args, "port", None) or settings.get("port")
    if not port:
        raise ValueError(f"give --port (or port in the [{section}] table of --config)")
    return str(port)


def identity_from_args(args: argparse.Namespace, config: zenoh.Config | None = None) -> str | None:
    """The identity this command acts under: --identity (or env ARMHAND_IDENTITY), else the
    one its Zenoh config authenticates as, else None (anonymous). ValueError if unusable."""
    config = config if config is not None else config_from_args(args)
    return resolve(getattr(args, "identity", None), config)


def add_require_identity_argument(parser: argparse.ArgumentParser, section: str) -> None:
    """--require-identity / --no-require-identity for a device server."""
    parser.add_argument("--require-identity", action=argparse.BooleanOptionalAction, default=None,
                        help="take from anonymous callers (the plain P/<device>/cmd) only stop and reads; the rest "
                             "must come on P/<device>/cmd/as/<identity> (default: on when this server's Zenoh config "
                             f"is secured by mTLS or user/password; also require_identity in the [{section}] table)")


def require_identity_from_args(args: argparse.Namespace, settings: dict[str, Any],
                               config: zenoh.Config | None = None) -> bool:
    """The flag, else the settings' `require_identity`, else whether the Zenoh config is secured."""
    flag = getattr(args, "require_identity", None)
    if flag is not None:
        return bool(flag)
    if "require_identity" in settings:
        value = settings["require_identity"]
        if not isinstance(value, bool):
            raise ValueError(f"require_identity must be true or false, not {value!r}")
        return value
    return config_is_secured(config if config is not None else config_from_args(args))
