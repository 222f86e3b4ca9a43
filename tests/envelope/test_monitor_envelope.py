"""The monitor draws the envelope file it is given: keep-out boxes and cylinders, a
half-space as a patch of its plane, the workspace as a wire box, in the world frame (metres),
read back from the recording."""

from __future__ import annotations

import numpy as np
import pytest

from armhand.client.monitor import entity_paths as paths
from tests.monitor.monitor_harness import PREFIX, monitor_running
from tests.monitor.recording import Recording

pytestmark = pytest.mark.timeout(60)

ENVELOPE = """
margin_mm = 5.0
[workspace]
lo = [-900.0, -700.0, -20.0]
hi = [900.0, 700.0, 1300.0]
[[keep_out]]
name = "table"
half_space = { normal = [0.0, 0.0, 1.0], offset = 10.0 }
[[keep_out]]
name = "camera stand"
cylinder = { center = [350.0, -500.0], radius = 40.0, z = [0.0, 900.0] }
[[keep_out]]
name = "crate"
box = { lo = [200.0, 300.0, 0.0], hi = [400.0, 500.0, 150.0] }
[radii]
shoulder = 75.0
"upper arm" = 60.0
elbow = 55.0
forearm = 45.0
wrist = 40.0
palm = 40.0
knuckles = 15.0
"index finger" = 9.0
"middle finger" = 9.0
"ring finger" = 9.0
"little finger" = 9.0
thumb = 10.0
"""


def component(recording: Recording, entity: str, name: str):
    values = [row[name] for row in recording.static[entity] if row.get(name) is not None]
    assert values, f"{entity} has no {name}: {recording.static[entity]}"
    return values[0]


async def test_the_monitor_draws_the_keep_out_volumes_and_the_workspace(tmp_path, zenoh_endpoint):
    envelope = tmp_path / "cell-envelope.toml"
    envelope.write_text(ENVELOPE)
    async with monitor_running(tmp_path, "--prefix", PREFIX, "--listen", zenoh_endpoint,
                               "--envelope", str(envelope)) as m:
        pass
    recording = Recording(m.path)
    keep_out = paths.ENVELOPE_KEEP_OUT
    for entity in (f"{keep_out}/table", f"{keep_out}/camera_stand", f"{keep_out}/crate", paths.ENVELOPE_WORKSPACE):
        assert component(recording, entity, "CoordinateFrame:frame") == [paths.WORLD_FRAME]

    crate_centre = component(recording, f"{keep_out}/crate", "Boxes3D:centers")[0]
    crate_half = component(recording, f"{keep_out}/crate", "Boxes3D:half_sizes")[0]
    np.testing.assert_allclose(crate_centre, [0.3, 0.4, 0.075], atol=1e-6)
    np.testing.assert_allclose(crate_half, [0.1, 0.1, 0.075], atol=1e-6)
    assert component(recording, f"{keep_out}/crate", "Boxes3D:labels") == ["crate"]

    stand = f"{keep_out}/camera_stand"
    np.testing.assert_allclose(component(recording, stand, "Cylinders3D:centers")[0], [0.35, -0.5, 0.45], atol=1e-6)
    assert component(recording, stand, "Cylinders3D:radii")[0] == pytest.approx(0.04)
    assert component(recording, stand, "Cylinders3D:lengths")[0] == pytest.approx(0.9)

    # The table's plane at z = 10 mm, spanning the workspace.
    corners = np.array(component(recording, f"{keep_out}/table", "Mesh3D:vertex_positions"))
    np.testing.assert_allclose(corners[:, 2], 0.01, atol=1e-6)
    assert corners[:, 0].min() == pytest.approx(-0.9) and corners[:, 0].max() == pytest.approx(0.9)

    workspace = paths.ENVELOPE_WORKSPACE
    np.testing.assert_allclose(component(recording, workspace, "Boxes3D:half_sizes")[0], [0.9, 0.7, 0.66], atol=1e-6)
    np.testing.assert_allclose(component(recording, workspace, "Boxes3D:centers")[0], [0.0, 0.0, 0.64], atol=1e-6)
