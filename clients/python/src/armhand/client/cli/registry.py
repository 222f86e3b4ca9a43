"""Every `armhand` subcommand: where it lives, what it does, and which distribution has it.

Modules are imported only when their command runs, so a vision PC that installed the
client alone can still run `armhand --help` and the commands it has; a command whose
distribution is not installed says which one to install. A command module exposes HELP
(one line), add_arguments(parser) and run(args) -> int."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

# The extra the monitor commands need, and what it brings.
MONITOR = "armhand-client[monitor]"
MONITOR_NEEDS = ("rerun", "armhand.kinematics")


@dataclass(frozen=True)
class Command:
    words: tuple[str, ...]
    module: str
    help: str
    distribution: str
    needs: tuple[str, ...] = ()  # modules of an extra, besides the command's own module

    @property
    def name(self) -> str:
        return " ".join(self.words)

    def available(self) -> bool:
        return all(_findable(m) for m in (self.module, *self.needs))

    def missing(self) -> str:
        """What to tell a user of this machine when the command's distribution is absent."""
        return f"armhand {self.name} needs {self.distribution}: {install_hint(self.distribution)}"


def install_hint(distribution: str) -> str:
    return f"pip install '{distribution}'" if "[" in distribution else f"pip install {distribution}"


def _findable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ImportError:  # a parent package is absent (or fails to import)
        return False


COMMANDS: tuple[Command, ...] = (
    Command(("demo",), "armhand.cell.demo_command", "the whole cell on simulators: a pick-and-place with a live view", "armhand-cell"),
    Command(("up",), "armhand.cell.up_command", "start the services of a config (one machine: all of them)", "armhand-cell"),
    Command(("sim", "cr1"), "armhand.arm.sim_command", "CR1-571 controller simulator on a pseudo-terminal", "armhand-arm"),
    Command(("sim", "ssc32"), "armhand.hand.sim_command", "SSC-32 servo controller simulator on a pseudo-terminal", "armhand-hand"),
    Command(("sim", "vision"), "armhand.coordinator.vision_sim_command", "simulated camera publishing detected objects", "armhand-coordinator"),
    Command(("serve", "arm"), "armhand.arm.serve_command", "arm device server (CR1 over RS-232)", "armhand-arm"),
    Command(("serve", "hand"), "armhand.hand.serve_command", "hand device server (SSC-32 over serial)", "armhand-hand"),
    Command(("serve", "kin"), "armhand.kinservice.serve_command", "kinematics service (FK/IK queries)", "armhand-kinservice"),
    Command(("serve", "coord"), "armhand.coordinator.serve_command", "coordinator (synchronised arm+hand sequences)", "armhand-coordinator"),
    Command(("arm",), "armhand.client.cli.arm_command", "one-shot arm commands (MOV, MVS, SPD, GETPOSITION, ...)", "armhand-client"),
    Command(("arm", "jog"), "armhand.client.cli.jog_command", "jog the arm from the keyboard (joints or tool frame) and teach named poses", "armhand-client"),
    Command(("hand",), "armhand.client.cli.hand_command", "one-shot hand commands (MOVEHAND, limits, ...)", "armhand-client"),
    Command(("hand", "calibrate"), "armhand.hand.calibrate_command", "calibrate the hand's servos from a terminal into a calibration file", "armhand-hand"),
    Command(("coord",), "armhand.client.cli.coord_command", "run, stop and watch sequences (pick-and-place, documents)", "armhand-client"),
    Command(("kin",), "armhand.client.cli.kin_command", "kinematics from the command line (fk, ik, hand fk/ik)", "armhand-client"),
    Command(("state",), "armhand.client.cli.state_command", "print the cell's live state", "armhand-client"),
    Command(("doctor",), "armhand.client.cli.doctor_command", "find the SSC-32 and CR1 ports; check Zenoh, services, clocks, permissions", "armhand-client"),
    Command(("monitor",), "armhand.client.monitor.monitor_command", "live Rerun view of the cell", MONITOR, MONITOR_NEEDS),
    Command(("record",), "armhand.client.monitor.record_command", "record the cell into an .rrd file", MONITOR, MONITOR_NEEDS),
    Command(("urdf",), "armhand.client.monitor.urdf_command", "export the URDF of the arm with the hand", MONITOR, MONITOR_NEEDS),
    Command(("router",), "armhand.client.cli.router_command", "run a Zenoh router from a json5 config", "armhand-client"),
    Command(("bench",), "armhand.tools.bench.command", "benchmarks (kin, arm, hand, coord, monitor, load)", "armhand-tools"),
    Command(("calibrate", "arm-timing"), "armhand.arm.calibrate_timing_command", "fit the arm's motion timing on the controller; write a timing overlay", "armhand-arm"),
    Command(("echo",), "armhand.client.cli.echo_command", "print the messages on a key expression, decoded (JSON lines or a table)", "armhand-client"),
    Command(("hz",), "armhand.client.cli.hz_command", "rate, gaps and age of the messages on a key expression", "armhand-client"),
    Command(("list",), "armhand.client.cli.list_command", "services alive, their keys, routers and sessions", "armhand-client"),
    Command(("replay",), "armhand.client.recordings.replay_command", "publish a recording's states, events and detections again on Zenoh", MONITOR, MONITOR_NEEDS),
    Command(("export",), "armhand.client.recordings.export_command", "convert a recording to a ROS 2 bag (MCAP)", MONITOR, MONITOR_NEEDS),
    Command(("schema",), "armhand.client.cli.schema_command", "export the wire contract as JSON Schema files", "armhand-client"),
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
