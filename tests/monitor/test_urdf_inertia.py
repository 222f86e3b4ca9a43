"""The URDF's inertial elements: physically valid, the stated masses spread by volume, each
link's inertia that of its collision capsules (checked by sampling points in the capsules
read back from the file), and marked as estimates; `--envelope` changes the bodies."""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from armhand.client.monitor.urdf import cell_urdf, to_urdf
from armhand.client.monitor.urdf_inertia import ARM_MASS_KG, HAND_MASS_KG
from armhand.client.monitor.urdf_model import build_cell_model
from tests.fixtures.cli_in_process import run_cli_blocking
from tests.monitor.test_urdf_yourdfpy import urdf_capsules

ARM_LINKS = ("base_link", *(f"link{i}" for i in range(1, 7)))
SAMPLES_PER_CAPSULE = 30_000


def load(text: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.BytesIO(text.encode()), load_meshes=False)


@pytest.fixture(scope="module")
def cell() -> yourdfpy.URDF:
    return load(cell_urdf())


def inertials(urdf: yourdfpy.URDF) -> dict[str, yourdfpy.Inertial]:
    return {link.name: link.inertial for link in urdf.robot.links if link.inertial is not None}


def test_every_inertia_is_physically_valid(cell: yourdfpy.URDF):
    found = inertials(cell)
    assert len(found) == 7 + 1 + 1 + 15  # arm bodies, palm, thumb abduction link, 15 phalanges
    for name, inertial in found.items():
        I = inertial.inertia  # noqa: E741
        assert inertial.mass > 0.0, name
        assert np.array_equal(I, I.T), name
        principal = np.linalg.eigvalsh(I)
        assert principal.min() > 0.0, (name, principal)  # positive definite
        a, b, c = principal
        slack = 1e-12 * principal.max()
        assert a + b >= c - slack, (name, principal)  # the triangle inequality a simulator checks
        diagonal = np.diag(I)
        assert all(diagonal.sum() - 2 * d >= -slack for d in diagonal), (name, diagonal)
        assert np.allclose(inertial.origin[:3, :3], np.eye(3)), name  # the tensor is in the link's axes


def test_masses_are_the_stated_totals_spread_by_volume(cell: yourdfpy.URDF):
    found = inertials(cell)
    arm = {name: inertial for name, inertial in found.items() if name in ARM_LINKS}
    hand = {name: inertial for name, inertial in found.items() if name not in ARM_LINKS}
    assert sum(i.mass for i in arm.values()) == pytest.approx(ARM_MASS_KG, rel=1e-9)
    assert sum(i.mass for i in hand.values()) == pytest.approx(HAND_MASS_KG, rel=1e-9)
    capsules = urdf_capsules(cell)
    spheres = sphere_only_bodies(cell)
    for part in (arm, hand):
        # One density per device: mass over the volume of the link's capsules.
        densities = [part[link].mass / volume_m3(link, capsules, spheres) for link in part]
        assert max(densities) == pytest.approx(min(densities), rel=1e-9), densities


def sphere_only_bodies(urdf: yourdfpy.URDF) -> dict[str, tuple[str, np.ndarray, float]]:
    """Bodies that are a single sphere (link4, link5, the thumb's abduction link): (link, centre mm, radius mm)."""
    found = {}
    for link in urdf.robot.links:
        names = {c.name for c in link.collisions}
        for c in link.collisions:
            is_capsule_end = c.name.endswith(("_start", "_end")) and c.name.rsplit("_", 1)[0] in names
            if c.geometry.sphere is not None and not is_capsule_end:
                found[c.name] = (link.name, c.origin[:3, 3] * 1000.0, c.geometry.sphere.radius * 1000.0)
    return found


def volume_m3(link: str, capsules: dict, spheres: dict) -> float:
    total = sum(math.pi * r * r * np.linalg.norm(b - a) + 4 / 3 * math.pi * r**3
                for owner, a, b, r in capsules.values() if owner == link)
    total += sum(4 / 3 * math.pi * r**3 for owner, _, r in spheres.values() if owner == link)
    return total * 1e-9


def sample_capsule(rng: np.random.Generator, a: np.ndarray, b: np.ndarray, r: float, n: int) -> np.ndarray:
    """n points uniform in the solid capsule (mm): rejection from its bounding box."""
    lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
    points = np.empty((0, 3))
    while len(points) < n:
        p = rng.uniform(lo, hi, size=(4 * n, 3))
        ab = b - a
        t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        inside = np.linalg.norm(p - (a + t[:, None] * ab), axis=1) <= r
        points = np.concatenate([points, p[inside]])
    return points[:n]


def test_each_inertia_is_that_of_the_links_collision_capsules(cell: yourdfpy.URDF):
    """Sampled independently of the code's closed forms: per link, each capsule's share of the
    mass by its volume, its points' second moments about the link's centre of mass."""
    rng = np.random.default_rng(7)
    capsules = urdf_capsules(cell)
    solids = list(capsules.values()) + [(link, c, c, r) for link, c, r in sphere_only_bodies(cell).values()]
    for name, inertial in inertials(cell).items():
        parts = [(a, b, r) for link, a, b, r in solids if link == name]
        assert parts, name
        volumes = np.array([math.pi * r * r * np.linalg.norm(b - a) + 4 / 3 * math.pi * r**3 for a, b, r in parts])
        masses = inertial.mass * volumes / volumes.sum()
        clouds = [sample_capsule(rng, a, b, r, SAMPLES_PER_CAPSULE) * 1e-3 for a, b, r in parts]
        centre = sum(m * cloud.mean(axis=0) for m, cloud in zip(masses, clouds, strict=True)) / inertial.mass
        tensor = np.zeros((3, 3))
        for m, cloud in zip(masses, clouds, strict=True):
            d = cloud - centre
            tensor += m * (np.mean(np.sum(d * d, axis=1)) * np.eye(3) - d.T @ d / len(d))
        size = max(np.linalg.norm(b - a) + 2 * r for a, b, r in parts) * 1e-3
        assert np.allclose(inertial.origin[:3, 3], centre, atol=0.01 * size), name
        assert np.allclose(inertial.inertia, tensor, atol=0.03 * np.abs(tensor).max()), (name, inertial.inertia, tensor)


def test_the_file_marks_the_inertials_as_estimates():
    text = cell_urdf()
    root = ET.fromstring(text, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    assert "ESTIMATES" in "".join(c.text or "" for c in root if c.tag is ET.Comment)
    for inertial in root.iter("inertial"):
        assert any(c.tag is ET.Comment and "estimate" in (c.text or "") for c in inertial)
    help_text = run_cli_blocking("urdf", "--help")
    assert help_text.returncode == 0 and "ESTIMATES" in help_text.stdout


def test_without_collisions_for_a_viewer_only_the_collisions_go():
    model = build_cell_model()
    full, viewer = ET.fromstring(to_urdf(model)), ET.fromstring(to_urdf(model, collisions=False))
    assert full.findall(".//collision") and not viewer.findall(".//collision")
    assert len(full.findall(".//visual")) == len(viewer.findall(".//visual"))
    assert len(full.findall(".//inertial")) == len(viewer.findall(".//inertial"))


def test_an_envelope_file_gives_the_collision_radii(tmp_path: Path):
    packaged = resources.files("armhand.kinematics").joinpath("data", "envelope.toml").read_text()
    edited = packaged.replace('"upper arm" = 60.0', '"upper arm" = 72.5')
    assert edited != packaged
    envelope = tmp_path / "envelope.toml"
    envelope.write_text(edited)
    out = tmp_path / "cell.urdf"
    result = run_cli_blocking("urdf", "--arm-only", "--envelope", str(envelope), "-o", str(out))
    assert result.returncode == 0, result.stderr
    urdf = load(out.read_text())
    assert urdf_capsules(urdf)["upper_arm"][3] == pytest.approx(72.5)
    # The arm's mass stays its total; the fatter upper arm takes a larger share of it.
    default = inertials(load(cell_urdf(with_hand=False)))
    found = inertials(urdf)
    assert sum(i.mass for i in found.values()) == pytest.approx(ARM_MASS_KG, rel=1e-9)
    assert found["link2"].mass > default["link2"].mass and found["link1"].mass < default["link1"].mass


def test_a_bad_envelope_is_refused_saying_what_is_wrong(tmp_path: Path):
    envelope = tmp_path / "envelope.toml"
    packaged = resources.files("armhand.kinematics").joinpath("data", "envelope.toml").read_text()
    envelope.write_text(packaged.replace("wrist = 40.0", "wrist = -1.0"))
    result = run_cli_blocking("urdf", "--envelope", str(envelope))
    assert result.returncode == 2 and result.stdout == ""
    assert "radii.wrist must be positive" in result.stderr
    missing = run_cli_blocking("urdf", "--envelope", str(tmp_path / "nowhere.toml"))
    assert missing.returncode == 2 and "cannot read" in missing.stderr and "nowhere.toml" in missing.stderr
