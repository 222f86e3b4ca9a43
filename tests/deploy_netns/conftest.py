"""One lab for the folder's tests: four namespace hosts, the secured router on A, the cell on B,
watchers on C and D. Building it costs 10-20 s on two cores, so the tests share it and each
one starts by waiting for the cell to be healthy (a test that breaks it must mend it).

pytest has no directory scope for a folder without __init__.py (a "package" fixture here
lives to the end of the session), so the lab is held here and closed after the folder's last
test: its simulators and servers poll all the time, and the rest of a full run needs the CPU."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.deploy_netns.netns_cell import ensure_healthy, prepare_arm
from tests.deploy_netns.netns_hosts import NetnsUnavailable, Topology
from tests.deploy_netns.netns_lab import OPERATOR, Lab

HERE = Path(__file__).resolve().parent
_current: dict[str, object] = {}  # "lab": the open Lab, or "failure": why building it failed


def _build(workdir: Path) -> Lab:
    topology = Topology(["a", "b", "c", "d"])
    topology.create(etc_hosts={"router.lab": "a"})
    lab = Lab(topology, workdir)
    try:
        lab.make_files()
        lab.start_router()
        simulators = lab.start_cell()
        lab.c_watch = lab.watcher("c", OPERATOR, "--alive")
        lab.d_watch = lab.watcher("d", "logger-pc", "--states", "--events", "--alive")
        for simulator in simulators:
            simulator.wait_for(lambda line: "simulator on" in line, timeout=60)
        lab.c_watch.ready()
        lab.d_watch.ready()
        ensure_healthy(lab, timeout=60)
        prepare_arm(lab)
    except BaseException:
        lab.close()
        raise
    return lab


def _close() -> None:
    lab = _current.pop("lab", None)
    if lab is not None:
        lab.close()


@pytest.fixture
def lab(tmp_path_factory) -> Lab:
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (ip netns add); run the netns tests as root")
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed (deploy/pki/make-lab-ca needs it)")
    if "failure" in _current:  # one slow failed build is enough; the others say why
        pytest.fail(f"the netns lab could not be built: {_current['failure']}", pytrace=False)
    if "lab" not in _current:
        try:
            _current["lab"] = _build(tmp_path_factory.mktemp("netns-lab"))
        except NetnsUnavailable as error:
            pytest.skip(str(error))
        except Exception as error:
            _current["failure"] = f"{type(error).__name__}: {error}"
            raise
    return _current["lab"]


@pytest.fixture
def healthy_lab(lab):
    ensure_healthy(lab, timeout=20)
    return lab


def pytest_runtest_teardown(item, nextitem):
    if nextitem is None or HERE not in Path(nextitem.path).resolve().parents:
        _close()


def pytest_sessionfinish(session, exitstatus):
    _close()  # interrupted runs too
