"""The Zenoh config every process builds (`armhand.runtime.zenoh_config`): the file in
ZENOH_CONFIG when no --zenoh-config is given, the flags on top of it, --zenoh-config over the
environment, and `--zenoh-config -` read from standard input. Checked with real sessions on
loopback: a config is what it lets a session reach."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import sys

import pytest
import zenoh

from armhand.runtime import Node
from armhand.runtime.zenoh_config import CONFIG_ENV, add_arguments, config_from_args
from armhand.schemas import KeySpace
from tests.fixtures.cli_in_process import run_cli
from tests.fixtures.hand_cell import PREFIX as HAND_PREFIX
from tests.fixtures.hand_cell import hand_cell
from tests.fixtures.zenoh_helpers import free_port


def _args(*words: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(list(words))


def _file(tmp_path, name: str, **config) -> str:
    path = tmp_path / name
    path.write_text(json.dumps(config))
    return str(path)


def _listening_on(endpoint: str) -> dict:
    return {"mode": "peer", "listen": {"endpoints": [endpoint]}, "scouting": {"multicast": {"enabled": False}}}


async def _reaches(config, endpoint: str) -> bool:
    """Whether a session opened with `config` is reached by a peer connecting to `endpoint`:
    the peer's publication arrives."""
    node = await Node.open(config, KeySpace("armhand-env-test"), "listener")
    # Its config from zenoh itself: build_config would start from ZENOH_CONFIG too.
    talker = zenoh.Config.from_json5(json.dumps({"mode": "peer", "connect": {"endpoints": [endpoint]},
                                                 "scouting": {"multicast": {"enabled": False}}}))
    peer = await Node.open(talker, KeySpace("armhand-env-test"), "talker")
    try:
        loop = asyncio.get_running_loop()
        arrived = asyncio.Event()
        subscriber = node.session.declare_subscriber("armhand-env-test/ping",
                                                     lambda _: loop.call_soon_threadsafe(arrived.set))
        publisher = peer.session.declare_publisher("armhand-env-test/ping")
        async with asyncio.timeout(10):  # guards a hang only: it arrives, or the test fails here
            while not arrived.is_set():  # again until the peers have met and the subscription is known
                publisher.put(b"ping")
                with contextlib.suppress(TimeoutError):
                    async with asyncio.timeout(0.1):
                        await arrived.wait()
        subscriber.undeclare()
        return True
    finally:
        peer.close()
        node.close()


def test_the_variable_is_zenohs_own():
    assert zenoh.Config.DEFAULT_CONFIG_PATH_ENV == CONFIG_ENV == "ZENOH_CONFIG"


async def test_the_file_in_zenoh_config_is_the_config_when_no_flag_names_one(tmp_path, monkeypatch):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    monkeypatch.setenv(CONFIG_ENV, _file(tmp_path, "env.json5", **_listening_on(endpoint)))
    config = config_from_args(_args())
    assert json.loads(config.get_json("listen/endpoints")) == [endpoint]
    assert await _reaches(config, endpoint)


async def test_the_flags_apply_on_top_of_the_environment_file(tmp_path, monkeypatch):
    from_file, from_flag = f"tcp/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
    monkeypatch.setenv(CONFIG_ENV, _file(tmp_path, "env.json5", **{**_listening_on(from_file), "mode": "client"}))
    config = config_from_args(_args("--listen", from_flag, "--zenoh-mode", "peer"))
    assert json.loads(config.get_json("listen/endpoints")) == [from_flag]
    assert json.loads(config.get_json("mode")) == "peer"
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False  # the file's, no flag said otherwise
    assert await _reaches(config, from_flag)


async def test_zenoh_config_flag_wins_over_the_environment(tmp_path, monkeypatch):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    monkeypatch.setenv(CONFIG_ENV, str(tmp_path / "no-such-config.json5"))  # read, it would fail
    config = config_from_args(_args("--zenoh-config", _file(tmp_path, "flag.json5", **_listening_on(endpoint))))
    assert await _reaches(config, endpoint)


async def test_zenoh_config_dash_reads_standard_input_through_a_pipe(monkeypatch):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    reading, writing = os.pipe()
    with os.fdopen(writing, "w") as pipe:
        pipe.write(json.dumps(_listening_on(endpoint)))
    with os.fdopen(reading) as stdin:
        monkeypatch.setattr(sys, "stdin", stdin)
        config = config_from_args(_args("--zenoh-config", "-"))
        assert await _reaches(config, endpoint)


@pytest.mark.timeout(60)
async def test_a_command_joins_the_cell_the_environment_file_names(tmp_path, zenoh_endpoint, monkeypatch):
    flags = ["--prefix", HAND_PREFIX, "--no-multicast-scouting"]
    async with hand_cell(tmp_path, zenoh_endpoint) as _:
        alone = await run_cli("hand", "get-state", *flags)
        assert alone.returncode == 3, alone.stderr  # no config, no scouting: nothing to reach
        monkeypatch.setenv(CONFIG_ENV, _file(tmp_path, "client.json5", connect={"endpoints": [zenoh_endpoint]}))
        joined = await run_cli("hand", "get-state", *flags)
        assert joined.returncode == 0 and "connected=True" in joined.stdout, joined.stderr
        nowhere = f"tcp/127.0.0.1:{free_port()}"
        monkeypatch.setenv(CONFIG_ENV, _file(tmp_path, "elsewhere.json5", connect={"endpoints": [nowhere]}))
        flag_wins = await run_cli("hand", "get-state", "--connect", zenoh_endpoint, *flags)
        assert flag_wins.returncode == 0, flag_wins.stderr
