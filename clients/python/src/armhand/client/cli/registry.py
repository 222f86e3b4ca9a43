"""Every `armhand` subcommand: where it lives and what it does.

Modules are imported only when their command runs, so a vision PC that installed the
client alone can still run `armhand --help` and the commands it has. A command module
exposes HELP (one line), add_arguments(parser) and run(args) -> int."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    words: tuple[str, ...]
    module: str
    help: str
    issue: int
    distribution: str

    @property
    def name(self) -> str:
        return " ".join(self.words)

    def available(self) -> bool:
        try:
            return importlib.util.find_spec(self.module) is not None
        except ModuleNotFoundError:
            return False


COMMANDS: tuple[Command, ...] = (
    Command(("demo",), "armhand.coordinator.demo_command", "the whole cell on simulators: a pick-and-place with a live view", 7, "armhand-coordinator"),
    Command(("up",), "armhand.coordinator.up_command", "start the services of a config (one machine: all of them)", 7, "armhand-coordinator"),
    Command(("sim", "cr1"), "armhand.arm.sim_command", "CR1-571 controller simulator on a pseudo-terminal", 4, "armhand-arm"),
    Command(("sim", "ssc32"), "armhand.hand.sim_command", "SSC-32 servo controller simulator on a pseudo-terminal", 5, "armhand-hand"),
    Command(("sim", "vision"), "armhand.coordinator.vision_sim_command", "simulated camera publishing detected objects", 7, "armhand-coordinator"),
    Command(("serve", "arm"), "armhand.arm.serve_command", "arm device server (CR1 over RS-232)", 4, "armhand-arm"),
    Command(("serve", "hand"), "armhand.hand.serve_command", "hand device server (SSC-32 over serial)", 5, "armhand-hand"),
    Command(("serve", "kin"), "armhand.kinematics.serve_command", "kinematics service (FK/IK queries)", 3, "armhand-kinematics"),
    Command(("serve", "coord"), "armhand.coordinator.serve_command", "coordinator (synchronised arm+hand sequences)", 7, "armhand-coordinator"),
    Command(("arm",), "armhand.client.cli.arm_command", "one-shot arm commands (MOV, MVS, SPD, GETPOSITION, ...)", 4, "armhand-client"),
    Command(("hand",), "armhand.client.cli.hand_command", "one-shot hand commands (MOVEHAND, limits, ...)", 5, "armhand-client"),
    Command(("coord",), "armhand.client.cli.coord_command", "run, stop and watch sequences (pick-and-place, documents)", 7, "armhand-client"),
    Command(("kin",), "armhand.client.cli.kin_command", "kinematics from the command line (fk, ik, hand fk/ik)", 3, "armhand-client"),
    Command(("state",), "armhand.client.cli.state_command", "print the cell's live state", 4, "armhand-client"),
    Command(("monitor",), "armhand.client.monitor.monitor_command", "live Rerun view of the cell", 6, "armhand-client[monitor]"),
    Command(("record",), "armhand.client.monitor.record_command", "record the cell into an .rrd file", 6, "armhand-client[monitor]"),
    Command(("urdf",), "armhand.client.monitor.urdf_command", "export the URDF of the arm with the hand", 6, "armhand-client[monitor]"),
    Command(("router",), "armhand.client.cli.router_command", "run a Zenoh router from a json5 config", 8, "armhand-client"),
    Command(("bench",), "armhand.client.cli.bench_command", "benchmarks (kin, arm, hand, coord, monitor, load)", 3, "armhand-client"),
    Command(("schema",), "armhand.client.cli.schema_command", "export the wire contract as JSON Schema files", 2, "armhand-client"),
)


def find(words: list[str]) -> tuple[Command | None, int]:
    """The command named by the leading words of argv, and how many words it used."""
    best: tuple[Command | None, int] = (None, 0)
    for command in COMMANDS:
        n = len(command.words)
        if tuple(words[:n]) == command.words and n > best[1]:
            best = (command, n)
    return best


def groups() -> set[str]:
    return {c.words[0] for c in COMMANDS if len(c.words) > 1}
