"""The documentation's diagrams say what their sources say: every machine, identity and
person of the roster in the topology, every measured step in the step-time chart."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

import pytest

from armhand.tools.pictures.step_times import step_times_svg
from armhand.tools.pictures.topology import read_roster, topology_svg

ROSTER = Path(__file__).resolve().parents[2] / "deploy" / "roster.toml"


def texts(svg: str) -> list[str]:
    return [element.text or "" for element in ElementTree.fromstring(svg).iter("{http://www.w3.org/2000/svg}text")]


def test_topology_names_every_machine_identity_and_person_of_the_roster():
    roster = read_roster(ROSTER)
    shown = texts(topology_svg(roster))
    for name, identity in roster["identities"].items():
        assert identity.get("host", name) in shown
        assert any(line.startswith(f"{name}: ") for line in shown), name
    for person in roster["people"]:
        assert person in shown
    arm_pc = next(line for line in shown if line.startswith("arm-pc: "))
    assert arm_pc == "arm-pc: serves arm, kin"


def test_step_chart_shows_each_measured_step_and_refuses_a_state_without_any():
    final = {"sequence": "pick", "elapsed_s": 1.5, "predicted_s": 1.2,
             "step_times": [{"name": "approach", "predicted_s": 0.7, "started_s": 0.0, "measured_s": 0.75},
                            {"name": "grasp", "predicted_s": 0.5, "started_s": 0.75, "measured_s": 0.6},
                            {"name": "not reached", "predicted_s": 0.2}]}  # fmt: skip
    shown = texts(step_times_svg(final))
    assert "approach" in shown and "grasp" in shown and "not reached" not in shown
    assert "0.70 / 0.75 s" in shown
    with pytest.raises(ValueError, match="no measured step times"):
        step_times_svg({"step_times": [{"name": "x", "predicted_s": 1.0}]})
