"""The cell as the lab's hosts see it: liveliness at C, states and events at D, and the
operator's commands from C. Shared by the netns tests."""

from __future__ import annotations

from tests.deploy_netns.netns_lab import OPERATOR, Lab, wait_until

ARM_ALIVE, HAND_ALIVE = "armhand/alive/arm", "armhand/alive/hand"
ARM_STATE, HAND_STATE = "armhand/arm/state", "armhand/hand/state"
ARM_EVENT, HAND_EVENT = "armhand/arm/event", "armhand/hand/event"


def operator(lab: Lab, *args: str, timeout: float = 20.0):
    """`armhand <args>` on C as the operator (alice); the CompletedProcess."""
    return lab.armhand("c", OPERATOR, *args, timeout=timeout)


def operator_ok(lab: Lab, *args: str, timeout: float = 20.0) -> str:
    result = operator(lab, *args, timeout=timeout)
    assert result.returncode == 0, f"armhand {' '.join(args)} -> {result.returncode}\n{result.stdout}\n{result.stderr}"
    return result.stdout


def states(lab: Lab, key: str = ARM_STATE, since: int = 0) -> list[dict]:
    return [r["msg"] | {"_t": r["t"]} for r in lab.d_watch.records(since) if r.get("key") == key]


def events(lab: Lab, key: str = ARM_EVENT, since: int = 0) -> list[dict]:
    return [r["msg"] | {"_t": r["t"]} for r in lab.d_watch.records(since) if r.get("key") == key]


def next_state(lab: Lab, key: str = ARM_STATE, timeout: float = 5.0, predicate=lambda s: True) -> dict:
    since = lab.d_watch.mark()
    record = lab.d_watch.wait_for(lambda r: r.get("key") == key and predicate(r["msg"]), timeout, since=since)
    return record["msg"] | {"_t": record["t"]}


def ensure_healthy(lab: Lab, timeout: float) -> None:
    """Router and services running, both tokens visible at C, both devices' states flowing to D
    and saying the server is connected to its device (a server publishes before its port
    opens, and retries the port with a back-off)."""
    for process in [lab.router, *lab.services.values()]:
        assert process is not None and process.alive(), f"{process and process.name} is not running\n{lab.dump()}"
    try:
        wait_until(lambda: {ARM_ALIVE, HAND_ALIVE} <= lab.c_watch.alive(), timeout, what="arm and hand alive at C")
        for key in (ARM_STATE, HAND_STATE):
            next_state(lab, key, timeout, predicate=lambda s: s["connected"])
    except TimeoutError as error:
        raise AssertionError(f"the lab is not healthy: {error}\n{lab.dump()}") from None


def prepare_arm(lab: Lab) -> None:
    """Operation right and servo on, as an operator does before the first move."""
    operator_ok(lab, "arm", "cntl", "on")
    operator_ok(lab, "arm", "servo", "on")


def wait_still(lab: Lab, timeout: float = 30.0) -> dict:
    """The first arm state, from now on, of an arm that is not moving."""
    return next_state(lab, ARM_STATE, timeout, predicate=lambda s: not s["moving"])


def farthest(candidates, q: list[float]) -> list[float]:
    """The candidate joint target farthest from `q`: a move that is sure to be seen."""
    return max(candidates, key=lambda target: sum(abs(a - b) for a, b in zip(target, q, strict=False)))
