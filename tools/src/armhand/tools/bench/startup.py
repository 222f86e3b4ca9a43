"""`armhand bench start`: what it costs each process to start, and the cell to come up.

Rows:
- per process (arm server, CR1 simulator, coordinator, kinematics service, vision simulator,
  hand server, SSC-32 simulator): the process's CPU seconds (all its threads, from
  /proc/<pid>/stat) at the moment it is alive (its liveliness token seen by the bench's
  router; a simulator: its "simulator on <pty>" line), and at the moment it logs that its
  kernels are loaded (the processes that load any). Each started alone, the others idle;
  device servers talk to simulators inside the bench's process. Goal: <= 0.7 s to alive.
- `armhand up --sim`: wall time from the command to every service alive (its "cell up"
  line) and both device servers connected to their simulators (seen by a client of the
  bench); with the kernel cache as it is (warm) and with an empty one (NUMBA_CACHE_DIR: a
  fresh installation compiling every kernel).
- `armhand demo` (recording to a temporary file when there is no display, as the command
  does by default): the whole command's wall time, warm and with an empty kernel cache.

Every row carries its goal and the figure measured in this run.

Bytecode: with PYTHONDONTWRITEBYTECODE set (as in some development shells) and no .pyc
files installed, every start compiles the source of every module it imports (numba's
alone ~1 s of CPU), which an installation from wheels does not do (pip writes .pyc files at
install). The rows are then measured twice: as this environment runs them ("as run here"),
and with a bytecode cache of the bench's own (PYTHONPYCACHEPREFIX in the temporary
directory, filled by a first start), which is what an installed cell sees.
"""

from __future__ import annotations

import asyncio
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

CLI = [sys.executable, "-m", "armhand.client.cli.main"]
GOAL_ALIVE_CPU_S = 0.7
GOAL_UP_S = {"warm": 3.0, "fresh": 12.0}
GOAL_DEMO_S = {"warm": 10.0, "fresh": 25.0}
KERNELS_LOADED = "kernels loaded"
AS_RUN_HERE, WITH_BYTECODE = "as run here", "with bytecode"
BYTECODE_CACHE = Path(tempfile.gettempdir()) / f"armhand-bench-pycache-{os.getuid()}"


def bytecode_conditions() -> tuple[str, ...]:
    """The conditions to measure in: both when this environment writes no bytecode."""
    return (AS_RUN_HERE, WITH_BYTECODE) if os.environ.get("PYTHONDONTWRITEBYTECODE") else (AS_RUN_HERE,)


def child_environment(bytecode: str, numba_cache: str | None = None) -> dict[str, str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    if bytecode == WITH_BYTECODE:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(BYTECODE_CACHE)
    if numba_cache is not None:
        env["NUMBA_CACHE_DIR"] = numba_cache
    return env
_TICKS = os.sysconf("SC_CLK_TCK")


def process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of a running process, every thread (clock-tick resolution)."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICKS


@dataclass(frozen=True)
class ProcessCase:
    name: str  # as the row shows it
    args: tuple[str, ...]  # after the CLI
    alive: str | None  # the liveliness token's service name; None: a simulator's start line
    kernels: bool  # whether it loads kernels (and logs when it has)
    port: str | None = None  # "cr1" / "ssc32": an in-bench simulator's link is its --port


CASES = (
    ProcessCase("arm server", ("serve", "arm"), "arm", True, port="cr1"),
    ProcessCase("CR1 simulator", ("sim", "cr1"), None, True),
    ProcessCase("coordinator", ("serve", "coord"), "coord", True),
    ProcessCase("kinematics service", ("serve", "kin"), "kin", True),
    ProcessCase("vision simulator", ("sim", "vision"), "vision-cam0", False),
    ProcessCase("hand server", ("serve", "hand"), "hand", False, port="ssc32"),
    ProcessCase("SSC-32 simulator", ("sim", "ssc32"), None, False),
)


async def _lines(stream: asyncio.StreamReader, found: dict[str, asyncio.Event], pid: int, cpu: dict) -> None:
    """Read a child's output; on the first line containing a word of `found`, note its CPU."""
    while line := await stream.readline():
        text = line.decode(errors="replace")
        for word, event in found.items():
            if word in text and not event.is_set():
                cpu[word] = process_cpu_s(pid)
                event.set()


async def _first_commands(case: ProcessCase, cell, loaded: asyncio.Event) -> dict:
    """A command sent the moment the service is alive (while it loads its kernels in the
    background, unless it already has) and again once it has: reply times in ms.
    Kinematics: a single-pose IK; arm: an MVJ of J1 by 1 degree (after CNTL and servo on);
    coordinator: status (a run needs the devices, which this bench does not start: a run
    that comes while the kernels load waits for them)."""
    if case.alive == "kin":
        async def command() -> None:
            await cell.kin.arm_ik([300.0, 0.0, 400.0, 180.0, 0.0, 180.0])
    elif case.alive == "coord":
        async def command() -> None:
            await cell.coord.status()
    elif case.alive == "arm":
        from armhand.runtime import Refused

        while True:  # until this server is on its line (a state seen may be an earlier server's)
            try:
                await cell.arm.cntl(True)
                break
            except Refused as refusal:
                if refusal.code != "not_ready":
                    raise
            await asyncio.sleep(0.02)
        await cell.arm.servo(True)
        q = await cell.arm.get_joints()

        async def command() -> None:
            q[0] += 1.0 if q[0] < 0 else -1.0
            await cell.arm.mvj(list(q))
            await cell.arm.wait_stop(timeout_s=10)
    else:
        return {}
    result = {}
    for when in ("during", "after"):
        if when == "after":
            await loaded.wait()
        elif loaded.is_set():
            result["during_note"] = "kernels were loaded before the first command"
        started = time.perf_counter()
        await command()
        result[f"first_command_{when}_ms"] = (time.perf_counter() - started) * 1e3
    return result


async def _measure_process(case: ProcessCase, supervisor, workdir: Path, timeout: float, bytecode: str,
                           cell=None) -> dict:
    node = supervisor.router
    args = [*CLI, *case.args]
    if case.alive is not None:
        args += supervisor.client_flags
    if case.port:
        args += ["--port", str(workdir / case.port)]
    if case.name == "CR1 simulator" or case.name == "SSC-32 simulator":
        args += ["--link", str(workdir / f"bench-{case.args[1]}")]
    args += ["--log-level", "info"]
    alive, loaded = asyncio.Event(), asyncio.Event()
    cpu: dict[str, float] = {}
    process = await asyncio.create_subprocess_exec(
        *args, stdin=asyncio.subprocess.DEVNULL, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
        env=child_environment(bytecode))
    started = time.monotonic()
    readers = []
    subscriber = None
    if case.alive is not None:
        def on_alive(_key: str, present: bool) -> None:
            if present and not alive.is_set():
                cpu["alive"] = process_cpu_s(process.pid)
                cpu["alive_wall"] = time.monotonic() - started
                alive.set()

        subscriber = node.watch_alive(node.keys.alive(case.alive), on_alive)
        readers.append(asyncio.create_task(_lines(process.stdout, {}, process.pid, cpu)))
    else:
        readers.append(asyncio.create_task(_lines(process.stdout, {"simulator on": alive}, process.pid, cpu)))
    readers.append(asyncio.create_task(_lines(process.stderr, {KERNELS_LOADED: loaded}, process.pid, cpu)))
    row = {"process": case.name, "python": bytecode, "goal_alive_cpu_s": GOAL_ALIVE_CPU_S}
    try:
        async with asyncio.timeout(timeout):
            await alive.wait()
            if "alive_wall" not in cpu:
                cpu["alive_wall"] = time.monotonic() - started
            if cell is not None:
                row.update(await _first_commands(case, cell, loaded))
            if case.kernels:
                await loaded.wait()
        row["alive_cpu_s"] = cpu.get("alive", cpu.get("simulator on"))
        row["alive_wall_s"] = cpu["alive_wall"]
        row["kernels_cpu_s"] = cpu.get(KERNELS_LOADED) if case.kernels else None
    except TimeoutError:
        row["error"] = f"not {'loaded' if alive.is_set() else 'alive'} within {timeout:g} s"
    finally:
        if subscriber is not None:
            subscriber.undeclare()
        if process.returncode is None:
            process.terminate()
        await process.wait()
        for reader in readers:
            reader.cancel()
    return row


async def _processes(timeout: float) -> list[dict]:
    from armhand.arm.simulator.cr1_simulator import CR1Simulator
    from armhand.cell.supervisor import Supervisor
    from armhand.client.cell import Cell
    from armhand.client.connection import open_node
    from armhand.hand.simulator import Ssc32Simulator

    supervisor = Supervisor("armhand-bench-start", log_level="warning")
    workdir = supervisor.workdir
    cr1 = CR1Simulator(link_path=str(workdir / "cr1"))
    ssc32 = Ssc32Simulator(link_path=str(workdir / "ssc32"))
    await cr1.start()
    await ssc32.start()
    await supervisor.start_router()
    cell = Cell(await open_node(prefix=supervisor.prefix, connect=[supervisor.endpoint], multicast_scouting=False,
                                mode="client", name="bench-start"))
    rows = []
    try:
        for bytecode in bytecode_conditions():
            for case in CASES:
                if bytecode == WITH_BYTECODE:  # the first start fills the bytecode cache
                    await _measure_process(case, supervisor, workdir, timeout, bytecode)
                rows.append(await _measure_process(case, supervisor, workdir, timeout, bytecode, cell))
    finally:
        cell.close()
        await supervisor.stop()
        await ssc32.stop()
        await cr1.stop()
    return rows


# -- the whole cell ------------------------------------------------------------------------


def _environment(cache: str, bytecode: str) -> tuple[dict[str, str], tempfile.TemporaryDirectory | None]:
    if cache == "warm":
        return child_environment(bytecode), None
    empty = tempfile.TemporaryDirectory(prefix="armhand-bench-numba-")
    return child_environment(bytecode, empty.name), empty


async def _up(cache: str, bytecode: str, timeout: float) -> dict:
    from armhand.cell.supervisor import free_port
    from armhand.client.cell import Cell
    from armhand.client.connection import open_node

    prefix, endpoint = f"armhand-bench-up-{os.getpid()}", f"tcp/127.0.0.1:{free_port()}"
    env, empty = _environment(cache, bytecode)
    row: dict = {"what": "armhand up --sim: to alive and connected", "cache": cache, "python": bytecode,
                 "goal_s": GOAL_UP_S[cache]}
    started = time.monotonic()
    process = await asyncio.create_subprocess_exec(
        *CLI, "up", "--sim", "--prefix", prefix, "--endpoint", endpoint, stdin=asyncio.subprocess.DEVNULL,
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT, env=env)
    cell = None
    output: list[str] = []
    try:
        async with asyncio.timeout(timeout):
            while True:
                line = (await process.stdout.readline()).decode(errors="replace")
                if not line:
                    raise RuntimeError("armhand up exited:\n" + "".join(output[-20:]))
                output.append(line)
                if line.startswith("cell up"):
                    break
            row["alive_s"] = time.monotonic() - started
            cell = Cell(await open_node(prefix=prefix, connect=[endpoint], multicast_scouting=False, mode="client",
                                        name="bench-start"))
            for device in (cell.arm, cell.hand):
                while not (await device.state(timeout)).get("connected"):
                    await asyncio.sleep(0.02)
            row["measured_s"] = time.monotonic() - started
    except (TimeoutError, RuntimeError) as error:
        row["error"] = str(error) or f"not up within {timeout:g} s"
    finally:
        if cell is not None:
            cell.close()
        if process.returncode is None:
            process.terminate()
        await process.wait()
        if empty is not None:
            empty.cleanup()
    return row


async def _demo(cache: str, bytecode: str, timeout: float) -> dict:
    env, empty = _environment(cache, bytecode)
    row: dict = {"what": "armhand demo: whole command", "cache": cache, "python": bytecode,
                 "goal_s": GOAL_DEMO_S[cache]}
    with tempfile.TemporaryDirectory(prefix="armhand-bench-demo-") as where:
        started = time.monotonic()
        process = await asyncio.create_subprocess_exec(
            *CLI, "demo", "--save", str(Path(where) / "demo.rrd"), "--prefix", f"armhand-bench-demo-{os.getpid()}",
            stdin=asyncio.subprocess.DEVNULL, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT, env=env)
        try:
            async with asyncio.timeout(timeout):
                output, _ = await process.communicate()
            row["measured_s"] = time.monotonic() - started
            if process.returncode != 0:
                row["error"] = f"exit {process.returncode}: " + output.decode(errors="replace")[-400:]
        except TimeoutError:
            process.terminate()
            await process.wait()
            row["error"] = f"not done within {timeout:g} s"
    if empty is not None:
        empty.cleanup()
    return row


def run_start_bench(fresh: bool = True, process_timeout: float = 90.0) -> list[dict]:
    """Every row of the part (see the module docstring); `fresh=False` leaves out the two
    empty-cache rows (each compiles every kernel, tens of seconds)."""
    rows = asyncio.run(_processes(process_timeout))
    caches = ("warm", "fresh") if fresh else ("warm",)
    for bytecode in bytecode_conditions():
        for cache in caches:
            rows.append(asyncio.run(_up(cache, bytecode, 180.0)))
        for cache in caches:
            rows.append(asyncio.run(_demo(cache, bytecode, 300.0)))
    return rows


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def format_rows(rows: list[dict]) -> str:
    header = f"{'process':<22} {'python':<14} {'CPU s to alive':>15} {'goal':>7} {'wall s':>7}"
    lines = [f"{header} {'CPU s to kernels loaded':>24}"]
    for r in rows:
        if "process" not in r:
            continue
        if "error" in r:
            lines.append(f"{r['process']:<22} {r['python']:<14} {r['error']}")
            continue
        goal = "<= " + format(r["goal_alive_cpu_s"], "g")
        lines.append(f"{r['process']:<22} {r['python']:<14} {r['alive_cpu_s']:>15.2f} {goal:>7} "
                     f"{r['alive_wall_s']:>7.2f} {_seconds(r['kernels_cpu_s']):>24}")
    commands = [r for r in rows if "first_command_during_ms" in r]
    if commands:
        lines.append("")
        lines.append(f"{'first command (needs kernels)':<30} {'python':<14} {'sent once alive ms':>19} "
                     f"{'after kernels loaded ms':>24}")
        for r in commands:
            what = {"arm server": "arm: MVJ J1 1 deg, to stopped", "kinematics service": "kin: one IK",
                    "coordinator": "coord: status"}[r["process"]]
            lines.append(f"{what:<30} {r['python']:<14} {r['first_command_during_ms']:>19.1f} "
                         f"{r['first_command_after_ms']:>24.1f}" + (f"  ({r['during_note']})" if "during_note" in r
                                                                      else ""))
    lines.append("")
    lines.append(f"{'whole cell':<44} {'python':<14} {'kernel cache':<13} {'measured s':>10} {'goal':>8}")
    for r in rows:
        if "what" not in r:
            continue
        measured = f"{r['measured_s']:>10.2f}" if "measured_s" in r else f"{'-':>10}"
        goal = f"{'<= ' + format(r['goal_s'], 'g'):>8}"
        extra = f"  ({r['error']})" if "error" in r else ""
        if not extra and "alive_s" in r:
            extra = f"  (every service alive at {r['alive_s']:.2f} s)"
        lines.append(f"{r['what']:<44} {r['python']:<14} {r['cache']:<13} {measured} {goal}{extra}")
    lines.append("fresh: an empty NUMBA_CACHE_DIR, so every kernel compiles, as on a new installation")
    if len(bytecode_conditions()) > 1:
        lines.append("as run here: PYTHONDONTWRITEBYTECODE is set, every start compiles its modules' sources; "
                     "with bytecode: a .pyc cache, as an installation from wheels has")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_start_bench()))
