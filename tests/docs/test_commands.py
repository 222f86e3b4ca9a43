"""Every shell block of README.md and docs/*.md runs as written (tests/docs/block_script.py
says the two things that differ), against one simulated cell started by the README's own
`armhand up --sim` line; blocks marked `<!-- not run: ... -->` say why they are not. Plain
one-line client commands run through the CLI's `main` in this process
(tests/docs/in_process.py), the rest in bash.

The README's Python example runs first; then the topic pages, in name order, and the
README's shell blocks last: its "cell by hand" ends with
the pick-and-place, which leaves the hand low over the table, where a page's first move could
be refused by the cell's envelope. Each page therefore switches on what it needs itself."""

from __future__ import annotations

import os
import re
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.docs.block_script import DOCUMENTED_ENDPOINT, FAILED, localised, long_running, script
from tests.docs.in_process import argv_of, needs_one_shell
from tests.docs.shell_blocks import REPO, Block, Command, all_blocks, blocks_of, documents
from tests.fixtures.cli_in_process import run_cli_blocking
from tests.fixtures.process_groups import OWN_GROUP, end_group
from tests.fixtures.zenoh_helpers import free_port

pytestmark = pytest.mark.cell

BLOCKS = sorted(all_blocks(), key=lambda block: block.path.name == "README.md")  # stable: pages, then README
CELL_LINE = re.compile(r"\buv run armhand up --sim\b")
BLOCK_GUARD_S = 120  # against a hang only


def _cell_command() -> Command:
    found = [c for b in blocks_of(REPO / "README.md") for c in b.commands if CELL_LINE.search(c.text)]
    assert found, "README.md shows no `uv run armhand up --sim` command: the cell the docs' commands use"
    return found[0]


CELL = _cell_command()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """Where the commands run: the checkout's top-level entries linked in (so `deploy/...`
    resolves), and the files the commands write (cell.urdf, run1.rrd, ...) land here."""
    path = tmp_path_factory.mktemp("docs")
    for entry in REPO.iterdir():
        if entry.name not in {".git", ".venv"} and not entry.name.endswith(".rrd"):
            (path / entry.name).symlink_to(entry)
    return path


@pytest.fixture(scope="module")
def shell_env(workdir) -> dict[str, str]:
    """The documented keys (armhand/...) and prefix as they are; the cell stays private
    because its router listens on a port of its own and no command looks for others:
    ZENOH_CONFIG (which every command honours) turns scouting off."""
    isolated = workdir / "isolated.json5"
    isolated.write_text("{scouting: {multicast: {enabled: false}, gossip: {enabled: false}}}\n")
    env = {k: v for k, v in os.environ.items() if k not in {"ARMHAND_PREFIX", "ARMHAND_IDENTITY", "DISPLAY"}}
    env["PATH"] = f"{REPO / '.venv' / 'bin'}{os.pathsep}{env['PATH']}"
    env["ZENOH_CONFIG"] = str(isolated)
    return env


@pytest.fixture(scope="module")
def endpoint(workdir, shell_env) -> Iterator[str]:
    """The README's `armhand up --sim ...` line, on a private endpoint, until the module ends."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up = subprocess.Popen(["bash", "-c", long_running(CELL, endpoint)], cwd=workdir, env=shell_env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **OWN_GROUP)
    output: list[str] = []
    up_seen = threading.Event()

    def read() -> None:
        for line in up.stdout:
            output.append(line)
            if "cell up" in line:
                up_seen.set()
        up_seen.set()  # ended: the assertion below tells which

    threading.Thread(target=read, daemon=True).start()
    try:
        up_seen.wait(timeout=180)
        assert any("cell up" in line for line in output), f"{CELL.text!r} did not start:\n{''.join(output)}"
        yield endpoint
    finally:
        end_group(up)


def test_the_documents_have_blocks_to_run():
    ran = [b for b in BLOCKS if b.not_run is None and b.commands]
    assert len(ran) >= 10, [b.where for b in BLOCKS]
    assert {b.path.name for b in ran} >= {"README.md", "cli.md", "tools.md"}
    assert CELL.forever, f"mark the README's cell line `# runs forever`: {CELL.text!r}"


PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def test_readme_python_runs_as_written(endpoint, workdir, shell_env):
    """The README's client example, first, on the cell as `up --sim` started it."""
    examples = [code for code in PYTHON_BLOCK.findall((REPO / "README.md").read_text()) if DOCUMENTED_ENDPOINT in code]
    assert examples, "README.md shows no Python example on the cell of `armhand up --sim`"
    for code in examples:
        python = str(REPO / ".venv" / "bin" / "python")
        done = subprocess.run([python, "-"], input=localised(code, endpoint), cwd=workdir, env=shell_env,
                              capture_output=True, text=True, timeout=BLOCK_GUARD_S)
        assert done.returncode == 0, f"README.md's Python example failed:\n{done.stderr[-4000:]}"


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.commands], ids=lambda b: b.where)
def test_block_runs_as_written(block: Block, endpoint, workdir, shell_env, monkeypatch):
    if block.not_run is not None:
        pytest.skip(f"not run: {block.not_run}")
    if needs_one_shell(block):
        _run_in_bash(block, endpoint, workdir, shell_env)
        return
    monkeypatch.chdir(workdir)
    for name in set(os.environ) - set(shell_env):
        monkeypatch.delenv(name)
    monkeypatch.setenv("ZENOH_CONFIG", shell_env["ZENOH_CONFIG"])
    for command in block.commands:
        if command == CELL:
            continue
        argv = argv_of(command, endpoint)
        if argv is None:
            _run_in_bash(Block(block.path, command.line, (command,)), endpoint, workdir, shell_env)
            continue
        result = run_cli_blocking(*argv)
        assert result.returncode == command.expected, (
            f"{block.path.name}:{command.line}: {command.text!r} ended with {result.returncode}, expected "
            f"{command.expected}\n--- stdout\n{result.stdout[-4000:]}\n--- stderr\n{result.stderr[-4000:]}")


def _run_in_bash(block: Block, endpoint: str, workdir: Path, env: dict[str, str]) -> None:
    process = subprocess.Popen(["bash", "-c", script(block, endpoint, skip=CELL)], cwd=workdir, env=env,
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               **OWN_GROUP)
    try:
        out, err = process.communicate(timeout=BLOCK_GUARD_S)
    finally:
        end_group(process)  # what a block left running in the background
    assert process.returncode == 0, (
        f"{block.where}: " + ("a command ended otherwise than documented" if process.returncode == FAILED
                              else f"the block's shell ended with {process.returncode}")
        + f"\n--- stdout\n{out[-4000:]}\n--- stderr\n{err[-4000:]}")


LINK = re.compile(r"\]\(([^)#\s]+)(#[^)\s]*)?\)")


@pytest.mark.parametrize("document", documents(), ids=lambda p: p.name)
def test_relative_links_lead_to_files(document: Path):
    missing = [target for target, _ in LINK.findall(document.read_text())
               if "://" not in target and not target.startswith("mailto:")
               and not (document.parent / target).exists()]
    assert not missing, f"{document.name} links to files that do not exist: {missing}"
