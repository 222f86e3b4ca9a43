"""The Rerun monitor, recorder and URDF export (`armhand monitor`, `armhand record`,
`armhand urdf`).

Everything that imports rerun lives in this package, so the rest of armhand-client never
loads it. The parts:

    urdf_model      the cell's kinematic tree (links, joints, geometry) from the TOML descriptions
    urdf_bodies     its collision bodies: the safety envelope's capsules, in the link frames
    urdf_inertia    its links' masses and inertias, estimated from those capsules
    urdf            that tree as URDF XML; urdf_command is `armhand urdf`
    spatial         rotations and unit conversions shared by the URDF and the logging
    entity_paths    where things go in a recording (entity paths, frames, timelines)
    inbox           samples handed from the event loop to the logging thread
    streams         what arrived per key: counts, publisher runs, gaps by seq
    pipeline        the logging thread: drain, decode, count, batch, log
    logging_sink    the cell in Rerun: 3D scene and plots from the states
    event_logging   events, alarms and coordinator progress as text logs
    targets         a move's target pose from the arm's events
    vision_logging  vision objects in the world, camera frames and images
    envelope_logging  the cell's keep-out volumes and workspace
    cameras         camera extrinsics from the cell description, --config and --camera
    blueprint       the viewer layout
    sinks           native viewer, web viewer, remote viewer and file sinks
    session         one monitoring session: Zenoh subscriptions -> pipeline -> sinks
    monitor_command, record_command   `armhand monitor`, `armhand record`

(`armhand bench monitor` and the stand-in publisher of the cell's traffic it measures with
are in armhand-tools.)
"""
