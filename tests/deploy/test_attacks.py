"""Attacks on a secured cell (generated mTLS + ACL router, real arm, hand and coordinator
servers on the simulators, every session with its generated config; see secured_cell.py).
alice's program holds both devices' motion lease as alice/run-1. Each attack is refused, and
nothing reaches a device: the simulators run no motion they did not run before. STOP stays
open to every commander, and alice's SIGKILL still stops both devices (the dead-man) even
with bob holding a copy of her token.

[] from `ask` means no server got the query (the router dropped it): a server answers every
query that reaches it, if only with a refusal."""

from __future__ import annotations

import math
import shutil
import signal
import sys
import time
from pathlib import Path

import pytest

from tests.deploy.secured_cell import INTRUDER, P, SecuredCell, ask

pytestmark = [
    pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl is not installed (make-lab-ca needs it)"),
    pytest.mark.cell,
]
HOLDER = Path(__file__).with_name("deploy_lease_holder.py")
CLIENT = "run-1"
HOLDER_NAME = f"alice/{CLIENT}"
SLOW = 5  # arm joint override (%): a FAR move then takes seconds
FAR = ([-20.0, 40.0, 90.0, 0.0, 45.0, 0.0], [30.0, 20.0, 110.0, 20.0, 30.0, 30.0])


class Lab:
    def __init__(self, workdir: Path) -> None:
        self.cell = SecuredCell(workdir)
        self.observer = self.cell.observer
        self.alice = self.cell.session("alice")  # alice's own session: her identity, not her program's token
        self.bob = self.cell.session("bob")
        self.holders = 0
        self.holder = None
        self.limits = self.ok(self.alice, f"{P}/hand/cmd/as/alice", "limits")

    def ok(self, session, key: str, op: str, **fields) -> dict:
        replies = ask(session, key, op, **fields)
        assert len(replies) == 1 and replies[0][0] == "ok", (key, op, replies)
        return replies[0][1]

    def hold(self) -> None:
        """alice's program holds both leases (started again after a test killed it)."""
        if self.holder is not None and self.holder.poll() is None:
            return
        self.holders += 1
        name = f"alice-holder-{self.holders}"
        self.holder = self.cell.start(name, [sys.executable, str(HOLDER), str(self.cell.config("alice")), CLIENT])
        deadline = time.monotonic() + 60
        while '"holding"' not in self.cell.output(name):
            assert self.holder.poll() is None and time.monotonic() < deadline, self.cell.output(name)
            time.sleep(0.05)
        assert '"identity": "alice"' in self.cell.output(name)

    def hand_pose(self, f: float) -> list[list[float | None]]:
        return [
            [
                None if math.isnan(lo) or math.isnan(hi) or lo == hi else lo + f * (hi - lo)
                for lo, hi in zip(los, his, strict=False)
            ]
            for los, his in zip(self.limits["lo"], self.limits["hi"], strict=False)
        ]

    def arm_q(self) -> list[float]:
        return self.observer.latest(f"{P}/arm/state", since=self.observer.mark())["q"]

    def far_target(self) -> list[float]:
        q = self.arm_q()
        return max(FAR, key=lambda target: sum(abs(a - b) for a, b in zip(target, q, strict=False)))

    def sentinel(self, identity: str, session) -> None:
        """Something `identity` may do, sent after its forbidden attempts on the same link: once
        the observer has it, the router has dealt with everything sent before."""
        kind, key = {"hand-pc": ("put", f"{P}/hand/attack-sentinel"), "arm-pc": ("put", f"{P}/arm/attack-sentinel"),
                     "coordinator": ("put", f"{P}/coord/attack-sentinel"),
                     "vision-pc": ("put", f"{P}/vision/attack-sentinel"), "logger-pc": ("alive", f"{P}/alive/recorder"),
                     }.get(identity, ("alive", f"{P}/lease/{identity}/sentinel"))
        since = self.observer.mark()
        token = session.liveliness().declare_token(key) if kind == "alive" else session.put(key, b"sentinel")
        self.observer.wait_for(lambda k, seen, _v: k == kind and seen == key, timeout=10, since=since)
        if token is not None:
            token.undeclare()

    def wait_devices(self, arm: bool, hand: bool, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while self.cell.simulators.moving() != (arm, hand):
            assert time.monotonic() < deadline, (
                f"devices moving {self.cell.simulators.moving()}, wanted {(arm, hand)}; "
                f"motions {self.cell.simulators.motions()}"
            )
            time.sleep(0.02)


@pytest.fixture(scope="module")
def module_lab(tmp_path_factory):
    lab = Lab(tmp_path_factory.mktemp("secured-cell"))
    try:
        for op, value in (("cntl", True), ("servo", True)):
            lab.ok(lab.alice, f"{P}/arm/cmd/as/alice", op, on=value)
        # An SSC-32 servo jumps on its first move after power-up: position the hand once, so
        # that the timed moves below take their time.
        lab.hold()
        lab.ok(lab.alice, f"{P}/hand/cmd/as/alice", "move", q=lab.hand_pose(0.5), ms=0, client=CLIENT, mode="wait")
        yield lab
    finally:
        lab.cell.close()


@pytest.fixture
def lab(module_lab):
    module_lab.hold()
    module_lab.wait_devices(False, False, timeout=30)
    for device in ("arm", "hand"):  # and the servers know it (a stopped move is over for them too)
        module_lab.ok(module_lab.alice, f"{P}/{device}/cmd/as/alice", "wait_stop")
    return module_lab


def _forbidden(replies, naming: str | None = None) -> None:
    assert len(replies) == 1 and replies[0][0] == "err" and replies[0][1]["code"] == "forbidden", replies
    if naming:
        assert naming in replies[0][1]["message"], replies


def test_bob_cannot_release_alices_lease(lab):
    for device in ("arm", "hand"):
        _forbidden(ask(lab.bob, f"{P}/{device}/cmd/as/bob", "release", client=CLIENT), HOLDER_NAME)
        _forbidden(ask(lab.bob, f"{P}/{device}/cmd", "release", client=CLIENT))  # anonymous may not
        assert ask(lab.bob, f"{P}/{device}/cmd/as/alice", "release", client=CLIENT) == []  # not his key
    # Still alice's: bob's moves are refused naming her.
    _forbidden(ask(lab.bob, f"{P}/arm/cmd/as/bob", "mvj", target=lab.far_target(), client=CLIENT), HOLDER_NAME)
    _forbidden(ask(lab.bob, f"{P}/hand/cmd/as/bob", "move", q=lab.hand_pose(0.3), ms=300, client=CLIENT), HOLDER_NAME)


def test_bob_cannot_move_the_arm_or_the_hand(lab):
    before = lab.cell.simulators.motions()
    target, pose = lab.far_target(), lab.hand_pose(0.7)
    arm, hand = f"{P}/arm/cmd", f"{P}/hand/cmd"
    for key in (f"{arm}/as/bob", arm):
        for client in (None, CLIENT):
            extra = {} if client is None else {"client": client}
            _forbidden(ask(lab.bob, key, "mvj", target=target, **extra))
            _forbidden(ask(lab.bob, key.replace(arm, hand), "move", q=pose, ms=300, **extra))
            _forbidden(ask(lab.bob, key.replace(arm, hand), "move_pulses", pw={"0": 1500}, **extra))
    assert ask(lab.bob, f"{arm}/as/alice", "mvj", target=target, client=CLIENT) == []
    assert ask(lab.bob, f"{hand}/as/alice", "move", q=pose, ms=300, client=CLIENT) == []
    assert lab.cell.simulators.motions() == before and lab.cell.simulators.moving() == (False, False)


def test_bob_cannot_declare_lease_tokens_but_his_own(lab):
    since = lab.observer.mark()
    forged = [f"{P}/lease/alice/spare", f"{P}/lease/{CLIENT}", f"{P}/lease/alice", f"{P}/lease/coordinator/seq"]
    tokens = [lab.bob.liveliness().declare_token(key) for key in forged]
    lab.sentinel("bob", lab.bob)
    seen = {key for kind, key, _ in lab.observer.since(since) if kind == "alive"}
    assert seen == {f"{P}/lease/bob/sentinel"}, seen
    for token in tokens:
        token.undeclare()


ATTACKERS = {"arm": ("hand-pc", "coordinator", "vision-pc", "logger-pc", "bob"),
             "hand": ("arm-pc", "coordinator", "vision-pc", "logger-pc", "bob"),
             "coord": ("arm-pc", "hand-pc", "vision-pc", "logger-pc", "bob")}
SERVED = {"arm": [f"{P}/arm/cmd", f"{P}/arm/cmd/as/alice"], "hand": [f"{P}/hand/cmd", f"{P}/hand/cmd/as/alice"],
          "coord": [f"{P}/coord/cmd"]}
CASES = [(device, attacker) for device, attackers in ATTACKERS.items() for attacker in attackers]


@pytest.mark.parametrize(("device", "attacker"), CASES, ids=[f"{a}-serves-{d}" for d, a in CASES])
def test_only_the_server_answers_its_keys(lab, device, attacker):
    session = lab.cell.session(attacker)
    got: list[str] = []

    def forge(query):
        with query:
            got.append(str(query.key_expr))
            query.reply(query.key_expr, b"forged")

    patterns = [f"{P}/{device}/cmd", f"{P}/{device}/**"] + ([f"{P}/{device}/cmd/as/*"] if device != "coord" else [])
    queryables = [session.declare_queryable(pattern, forge) for pattern in patterns]
    since = lab.observer.mark()
    session.put(f"{P}/{device}/state", b"forged")  # and it may not speak for the device either
    lab.sentinel(attacker, session)
    read = "status" if device == "coord" else "get_state"
    for key in SERVED[device]:
        replies = ask(lab.alice, key, read)
        assert [kind for kind, _ in replies] == ["ok"] and isinstance(replies[0][1], dict), (key, replies)
    assert got == []
    assert not [r for r in lab.observer.since(since) if r[2] == b"forged"]
    for queryable in queryables:
        queryable.undeclare()
    session.close()


def test_vision_cannot_query_the_arm_hand_or_coordinator(lab):
    vision = lab.cell.session("vision-pc")
    before = lab.cell.simulators.motions()
    for key, op, fields in ((f"{P}/hand/cmd", "get_state", {}), (f"{P}/hand/cmd", "move", {"q": lab.hand_pose(0.6)}),
                            (f"{P}/hand/cmd/as/vision-pc", "get_state", {}), (f"{P}/arm/cmd", "stop", {}),
                            (f"{P}/arm/cmd/as/vision-pc", "mvj", {"target": lab.far_target()}),
                            (f"{P}/coord/cmd", "status", {}), (f"{P}/coord/cmd", "run", {"name": "pick"})):
        assert ask(vision, key, op, **fields) == [], (key, op)
    assert lab.cell.simulators.motions() == before
    # The same reads from alice are answered: the keys are served, only vision is kept out.
    for key, op in ((f"{P}/hand/cmd/as/alice", "get_state"), (f"{P}/coord/cmd", "status")):
        assert [kind for kind, _ in ask(lab.alice, key, op)] == ["ok"]


def test_logger_cannot_command_the_hand_or_coordinator(lab):
    logger = lab.cell.session("logger-pc")
    before = lab.cell.simulators.motions()
    since = lab.observer.mark()
    for key, op, fields in ((f"{P}/hand/cmd", "move", {"q": lab.hand_pose(0.6), "ms": 300}),
                            (f"{P}/hand/cmd/as/logger-pc", "move", {"q": lab.hand_pose(0.6), "ms": 300}),
                            (f"{P}/hand/cmd", "stop", {}), (f"{P}/coord/cmd", "run", {"name": "pick"}),
                            (f"{P}/coord/cmd", "stop", {})):
        assert ask(logger, key, op, **fields) == [], (key, op)
    assert lab.cell.simulators.motions() == before
    lab.sentinel("logger-pc", logger)
    assert not [r for r in lab.observer.since(since) if r[1] == f"{P}/coord/event"]  # the coordinator heard nothing
    assert lab.ok(lab.alice, f"{P}/coord/cmd", "status")["state"]["state"] == "idle"


def test_an_unknown_certificate_from_the_lab_ca_can_do_nothing(lab):
    intruder = lab.cell.session(INTRUDER)
    assert intruder.info.routers_zid()  # the CA signed it: the session opens ...
    delivered: list[str] = []
    subscribers = [intruder.declare_subscriber(f"{P}/**", lambda s: delivered.append(str(s.key_expr))),
                   intruder.liveliness().declare_subscriber(f"{P}/**", lambda s: delivered.append(str(s.key_expr)),
                                                            history=True)]
    before = lab.cell.simulators.motions()
    since = lab.observer.mark()
    for key, op, fields in ((f"{P}/arm/cmd", "get_state", {}), (f"{P}/arm/cmd", "stop", {}),
                            (f"{P}/arm/cmd/as/{INTRUDER}", "mvj", {"target": lab.far_target()}),
                            (f"{P}/hand/cmd", "stop", {}), (f"{P}/coord/cmd", "status", {}),
                            (f"{P}/kin/arm/fk", "fk", {"q": [0.0] * 6})):
        assert ask(intruder, key, op, **fields) == [], (key, op)
    # ... but it is delivered nothing: the cell publishes all the while, the observer
    # (subscribed later) gets plenty, the intruder no sample and no token.
    for _ in range(20):
        lab.observer.latest(f"{P}/hand/state", since=lab.observer.mark())
    assert delivered == []
    forged = [f"{P}/arm/state", f"{P}/vision/cam0/objects"]
    for key in forged:
        intruder.put(key, b"forged")
    tokens = [intruder.liveliness().declare_token(key) for key in (f"{P}/lease/{INTRUDER}/x", f"{P}/alive/arm-2")]
    lab.observer.latest(f"{P}/hand/state", since=lab.observer.mark())
    # Its own session hands its puts and tokens to its own subscribers; nothing else arrives.
    assert set(delivered) <= {*forged, f"{P}/lease/{INTRUDER}/x", f"{P}/alive/arm-2"}, delivered
    zid = str(intruder.info.zid())
    for token in tokens:
        token.undeclare()
    for subscriber in subscribers:
        subscriber.undeclare()
    intruder.close()
    lab.cell.router.wait_for(lambda line: line.startswith("left:") and zid in line, timeout=10)
    lab.sentinel("vision-pc", lab.cell.session("vision-pc"))  # after the router dropped the intruder
    assert not [r for r in lab.observer.since(since) if r[2] == b"forged" or INTRUDER in r[1] or r[1].endswith("arm-2")]
    assert lab.cell.simulators.motions() == before


def _stop_all(lab) -> None:
    """A failed test leaves nothing moving for the next one (STOP is open to alice too)."""
    for device in ("arm", "hand"):
        ask(lab.alice, f"{P}/{device}/cmd", "stop")


def test_stop_from_bob_works_while_alice_holds(lab):
    alice_arm, alice_hand = f"{P}/arm/cmd/as/alice", f"{P}/hand/cmd/as/alice"
    lab.ok(lab.alice, alice_arm, "jovrd", value=SLOW)  # the move still runs when bob stops it
    try:
        lab.ok(lab.alice, alice_arm, "mvj", target=lab.far_target(), client=CLIENT)
        lab.ok(lab.alice, alice_hand, "move", q=lab.hand_pose(0.1), ms=6000, client=CLIENT)
        lab.wait_devices(True, True, timeout=10)
        assert lab.ok(lab.bob, f"{P}/arm/cmd", "stop") is not None  # the plain key: open to every commander
        assert lab.ok(lab.bob, f"{P}/hand/cmd/as/bob", "stop") is not None  # and under his own name
        lab.wait_devices(False, False, timeout=3)
        assert lab.cell.simulators.last_arm_motion().stopped
    finally:
        _stop_all(lab)


def test_sigkilled_holder_stops_both_devices_despite_bobs_copy_of_her_token(lab):
    copy = lab.bob.liveliness().declare_token(f"{P}/lease/alice/{CLIENT}")  # dropped by the router
    lab.sentinel("bob", lab.bob)
    alice_arm, alice_hand = f"{P}/arm/cmd/as/alice", f"{P}/hand/cmd/as/alice"
    lab.ok(lab.alice, alice_arm, "jovrd", value=SLOW)
    try:
        lab.ok(lab.alice, alice_arm, "mvj", target=lab.far_target(), client=CLIENT)
        lab.ok(lab.alice, alice_hand, "move", q=lab.hand_pose(0.9), ms=6000, client=CLIENT)
        lab.wait_devices(True, True, timeout=10)
        since = lab.observer.mark()
        lab.holder.send_signal(signal.SIGKILL)
        lab.holder.wait(timeout=10)
        lab.wait_devices(False, False, timeout=2.5)
        assert lab.cell.simulators.last_arm_motion().stopped  # cut short, not finished
        for device in ("arm", "hand"):
            event = lab.observer.latest(f"{P}/{device}/event", lambda e: e.get("kind") == "lease" and
                                        e.get("level") == "error", since=since, timeout=5)
            assert HOLDER_NAME in event["message"] and "vanished" in event["message"], event
        # The lease is free: bob moves now, without anyone releasing anything.
        lab.ok(lab.bob, f"{P}/hand/cmd/as/bob", "move", q=lab.hand_pose(0.5), ms=200)
    finally:
        copy.undeclare()
        _stop_all(lab)
