"""Vision in Rerun: detected objects drawn in the world through the camera's extrinsics,
the camera frames, and camera images when a vision client publishes them.

Objects are logged at the image's timestamp (`image_t`: when the scene looked like that),
so they line up with the arm at that moment. A camera without known extrinsics is drawn
at the world origin, and the monitor's log says so once.

Images: `P/vision/<camera>/image` carries armhand.schemas.vision.VisionImage (the encoded
picture, its `media_type` and `image_t`), or a bare JPEG or PNG file."""

from __future__ import annotations

import numpy as np
import rerun as rr

from armhand.client.monitor import entity_paths as paths
from armhand.client.monitor.blueprint import cell_blueprint
from armhand.client.monitor.logging_sink import Note
from armhand.client.monitor.spatial import METRES_PER_MM, rotation_to_quaternion
from armhand.kinematics import as_transform
from armhand.schemas import decode
from armhand.schemas.vision import VisionImage, VisionObjects

OBJECT_HALF_SIZE_M = 0.02
_MAGIC = {b"\xff\xd8\xff": "image/jpeg", b"\x89PNG\r\n\x1a\n": "image/png"}


class VisionLogger:
    def __init__(self, rec: rr.RecordingStream, cameras: dict[str, np.ndarray], note: Note) -> None:
        self.rec = rec
        self.cameras = dict(cameras)
        self.note = note
        self._drawn: set[str] = set()
        self._unplaced: set[str] = set()
        self._unreadable_images: set[str] = set()
        self._image_cameras: set[str] = set()

    def log_camera_frames(self) -> None:
        for camera in self.cameras:
            self._camera_frame(camera)

    def _camera_frame(self, camera: str) -> np.ndarray:
        extrinsics = self.cameras.get(camera)
        if camera not in self._drawn:
            self._drawn.add(camera)
            T = np.eye(4) if extrinsics is None else extrinsics
            self.rec.log(
                f"{paths.CAMERAS_3D}/{camera}",
                rr.Transform3D(
                    translation=T[:3, 3] * METRES_PER_MM,
                    quaternion=rotation_to_quaternion(T[:3, :3]),
                    parent_frame=paths.WORLD_FRAME,
                    child_frame=paths.camera_frame(camera),
                ),
                rr.TransformAxes3D(0.08, show_frame=True),
                static=True,
            )
            self.rec.log(f"{paths.VISION_3D}/{camera}", rr.CoordinateFrame(paths.WORLD_FRAME), static=True)
        return np.eye(4) if extrinsics is None else extrinsics

    def log_objects(self, message: VisionObjects) -> None:
        camera = message.camera
        if camera not in self.cameras and camera not in self._unplaced:
            self._unplaced.add(camera)
            self.note("warning", f"camera {camera!r} has no extrinsics (give --camera {camera}=X,Y,Z,A,B,C or a "
                                 "[cameras] table in --config): its objects are drawn as if it sat at the world origin",
                      message.t)  # fmt: skip
        extrinsics = self._camera_frame(camera)
        poses = [extrinsics @ as_transform(np.array(o.pose, dtype=np.float64)) for o in message.objects]
        centres = np.array([T[:3, 3] * METRES_PER_MM for T in poses]).reshape(-1, 3)
        rotations = rotation_to_quaternion(np.array([T[:3, :3] for T in poses]).reshape(-1, 3, 3))
        labels = [f"{o.label} {o.id} ({o.score:.2f})" for o in message.objects]
        self.rec.set_time(paths.TIME, timestamp=message.image_t)
        self.rec.log(f"{paths.VISION_3D}/{camera}",
                     rr.Boxes3D(centers=centres, half_sizes=[[OBJECT_HALF_SIZE_M] * 3] * len(labels),
                                quaternions=rotations, labels=labels, show_labels=True))

    def log_image(self, camera: str, payload: bytes, t_received: float) -> None:
        media_type = next((kind for magic, kind in _MAGIC.items() if payload.startswith(magic)), None)
        data, image_t = payload, t_received
        if media_type is None:
            try:
                message = decode(payload, VisionImage)
            except ValueError as error:  # a foreign payload: say so once per camera, never die on input
                if camera not in self._unreadable_images:
                    self._unreadable_images.add(camera)
                    self.note("warning", f"camera {camera!r}: an image payload that is neither JPEG/PNG nor a "
                                         f"VisionImage ({error})", t_received)
                return
            data, image_t = message.data, message.image_t
            media_type = message.media_type or next((k for m, k in _MAGIC.items() if data.startswith(m)), None)
        if camera not in self._image_cameras:
            # A new camera gets a tab in the layout (this resets a layout the user changed).
            self._image_cameras.add(camera)
            self.rec.send_blueprint(cell_blueprint(tuple(sorted(self._image_cameras))))
        self.rec.set_time(paths.TIME, timestamp=image_t)
        self.rec.log(f"{paths.IMAGES}/{camera}/image", rr.EncodedImage(contents=data, media_type=media_type))
