"""`armhand up`: start the services of a cell and keep them running until Ctrl-C."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from armhand.cell.supervisor import Supervisor, start_simulated_cell
from armhand.runtime import exit_codes
from armhand.runtime.file_arguments import is_stdin, read_stdin
from armhand.runtime.zenoh_config import config_from_args, settings_from_args

HELP = "start the services of a config (one machine: all of them; --sim: on simulators)"
DESCRIPTION = """Start a cell's services on this machine and keep them until Ctrl-C / SIGTERM.

  armhand up --sim                 both simulators on pseudo-terminals + arm, hand, kin and
                                   coord services, joined by a Zenoh router on loopback
  armhand up --config lab.toml     the services listed in [up] services (e.g. ["arm", "kin"]),
                                   with their ports from the [arm] / [hand] tables
  armhand up --config deploy/hosts/arm-pc/services.toml --zenoh-config deploy/hosts/arm-pc/routed.json5
                                   the same, joining the lab's router instead of starting one

Other programs join the cell with `--connect <the printed endpoint>` (e.g. `armhand state
--connect tcp/127.0.0.1:7447`). `--config -` (or `--zenoh-config -`) reads the file from
standard input: `armhand up --config - < lab.toml`.

Exit status: 0 stopped by Ctrl-C / SIGTERM, 1 a service failed (to start or later), 2 bad
arguments or settings."""

SERVICES = ("arm", "hand", "kin", "coord")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sim", action="store_true", help="run on the CR1 and SSC-32 simulators (and a simulated camera)"
    )
    parser.add_argument("--endpoint", help="router endpoint to listen on (default: a free port on 127.0.0.1)")


def _services(args: argparse.Namespace) -> list[str]:
    """The services of [up] services in --config; OSError or ValueError when unusable."""
    services = settings_from_args(args, "up").get("services", list(SERVICES))
    unknown = [s for s in services if s not in SERVICES]
    if unknown:
        raise ValueError(f"unknown service {', '.join(unknown)} in [up] services; choose from {', '.join(SERVICES)}")
    return services


async def _serve_config(supervisor: Supervisor, args: argparse.Namespace) -> None:
    services = _services(args)
    if supervisor.network_flags is not None:
        await supervisor.join(config_from_args(args))
    else:
        await supervisor.start_router()
    extra = ["--config", str(args.config)]
    await asyncio.gather(*(supervisor.spawn(s, "serve", s, *extra) for s in services))
    await supervisor.wait_alive(services)


def _lab_network_flags(args: argparse.Namespace) -> list[str] | None:
    """With --connect or --zenoh-config the services join that (lab) network; otherwise
    the supervisor runs a local router that they join."""
    if not (args.connect or args.zenoh_config):
        return None
    flags = [f for endpoint in args.connect for f in ("--connect", endpoint)]
    flags += [f for endpoint in args.listen for f in ("--listen", endpoint)]
    if args.zenoh_config:
        flags += ["--zenoh-config", str(args.zenoh_config)]
    if args.no_multicast_scouting:
        flags.append("--no-multicast-scouting")
    if args.zenoh_mode:
        flags += ["--zenoh-mode", args.zenoh_mode]
    return flags


def run(args: argparse.Namespace) -> int:
    if not args.sim and not args.config:
        print("armhand up: give --sim (simulators) or --config FILE (real devices)", file=sys.stderr)
        return exit_codes.USAGE
    with _stdin_as_files(args):
        try:
            if not args.sim:
                _services(args)
        except (OSError, ValueError) as error:  # TOMLDecodeError is a ValueError
            print(f"armhand up: {args.config}: {error}", file=sys.stderr)
            return exit_codes.USAGE
        return asyncio.run(_up(args))


@contextlib.contextmanager
def _stdin_as_files(args: argparse.Namespace) -> Iterator[None]:
    """A `-` of --config / --zenoh-config as a file the services are started with: each is
    its own process and cannot read this one's standard input."""
    with tempfile.TemporaryDirectory(prefix="armhand-up-") as folder:
        for name, file_name in (("config", "services.toml"), ("zenoh_config", "zenoh.json5")):
            if is_stdin(getattr(args, name)):
                path = Path(folder) / file_name
                path.write_text(read_stdin(), encoding="utf-8")
                setattr(args, name, path)
        yield


async def _up(args: argparse.Namespace) -> int:
    supervisor = Supervisor(
        args.prefix,
        args.endpoint,
        log_level=args.log_level if args.log_level != "info" else "warning",
        network_flags=None if args.sim else _lab_network_flags(args),
    )
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for signum in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(signum, stop.set)
    try:
        if args.sim:
            await start_simulated_cell(supervisor, with_vision=True)
        else:
            await _serve_config(supervisor, args)
        where = (
            f"router at {supervisor.endpoint}"
            if supervisor.network_flags is None
            else "on the lab network " + " ".join(supervisor.network_flags)
        )
        print(f"cell up under prefix {args.prefix!r}; {where}")
        for child in supervisor.children:
            print(f"  {child.name:<10} pid {child.process.pid}")
        print(
            f"join with: armhand state --connect {supervisor.endpoint} --no-multicast-scouting"
            "   (Ctrl-C stops the cell)",
            flush=True,
        )
        while not stop.is_set():
            crashed = supervisor.crashed()
            if crashed:
                for child in crashed:
                    print(
                        f"{child.name} exited with {child.process.returncode}:\n" + "".join(child.output[-20:]),
                        file=sys.stderr,
                    )
                return exit_codes.REFUSED
            try:
                async with asyncio.timeout(0.5):
                    await stop.wait()
            except TimeoutError:
                pass
        return exit_codes.OK
    except RuntimeError as error:
        print(f"armhand up: {error}", file=sys.stderr)
        return exit_codes.REFUSED
    finally:
        await supervisor.stop()
