"""The peer libraries of `armhand bench kin` model the same RV-2A as ours before they are
timed: their FK agrees with ours and their IK solutions go back through our FK to the target."""

import numpy as np

from armhand.kinematics import RV2A
from armhand.tools.peer_kinematics import PEER_PACKAGES, check_against, load_peers


def test_every_installed_peer_models_the_same_arm_and_the_others_say_why_not():
    arm = RV2A()
    peers, missing = load_peers(arm)
    assert {p.name for p in peers} | set(missing) == set(PEER_PACKAGES)
    assert "py-opw-kinematics (Rust)" in {p.name for p in peers}  # in the dev group
    for peer in peers:
        check = check_against(peer, arm, np.random.default_rng(7), n=80)
        assert check.agrees, f"{peer.name}: {check.describe()}"
    for why in missing.values():
        assert why.startswith(("not installed", "installed but failed"))


def test_a_peer_of_another_arm_is_caught(tmp_path):
    from importlib.resources import files

    from armhand.tools.peer_kinematics import OpwPeer

    text = (files("armhand.kinematics") / "data" / "rv2a.toml").read_text()
    longer_forearm = text.replace("d = [350.0, 0.0, 0.0, 250.0, 0.0, 0.0]", "d = [350.0, 0.0, 0.0, 260.0, 0.0, 0.0]")
    assert longer_forearm != text
    (tmp_path / "other.toml").write_text(longer_forearm)
    arm = RV2A()
    peer = OpwPeer(RV2A.from_file(tmp_path / "other.toml"))
    check = check_against(peer, arm, np.random.default_rng(8), n=40)
    assert not check.agrees and check.fk_max_error > 1.0
    assert "DISAGREES" in check.describe()
