"""The viewer layout: the 3D cell on the left; joint plots, speeds and the log on the right;
a tab per camera when images arrive. Time follows the devices' `time` timeline."""

from __future__ import annotations

import rerun.blueprint as rrb

from armhand.client.monitor import entity_paths as paths


def cell_blueprint(cameras_with_images: tuple[str, ...] = ()) -> rrb.Blueprint:
    scene = rrb.Spatial3DView(
        name="cell",
        origin="/",
        contents=[f"{paths.CELL}/**", "/world/**"],
        # Named frames, as in ROS: everything is shown in the world frame.
        spatial_information=rrb.SpatialInformation(target_frame=paths.WORLD_FRAME, show_axes=False),
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.1),
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(name="arm joints (deg)", origin=paths.ARM_JOINTS),
        rrb.TimeSeriesView(name="hand joints (deg)", origin=paths.HAND_JOINTS),
        rrb.Tabs(
            rrb.TimeSeriesView(name="speed (mm/s)", origin=paths.ARM_SPEED),
            rrb.TimeSeriesView(name="overrides (%)", origin=paths.ARM_OVERRIDE),
            rrb.TimeSeriesView(name="status", contents=[paths.ARM_STATUS, paths.HAND_STATUS]),
            rrb.TimeSeriesView(name="sequence step", origin=paths.COORD_STEP),
        ),
        rrb.TextLogView(name="events", origin=paths.LOG),
        row_shares=[3, 3, 2, 3],
    )
    left: rrb.Container | rrb.View = scene
    if cameras_with_images:
        images = [rrb.Spatial2DView(name=camera, origin=f"{paths.IMAGES}/{camera}") for camera in cameras_with_images]
        left = rrb.Vertical(scene, rrb.Tabs(*images), row_shares=[3, 2])
    return rrb.Blueprint(
        rrb.Horizontal(left, plots, column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=paths.TIME),
    )
