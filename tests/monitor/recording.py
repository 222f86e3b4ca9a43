"""Reading a monitor recording back as rows (the product's own reader, on rerun.chunk.RrdReader)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from armhand.client.recordings.rrd_rows import read_rrd


class Recording:
    """Rows per entity path: each row a dict of column name -> value (timelines as ints)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        rows = read_rrd(path)  # the product's own reader (replay and export use it)
        self.rows: dict[str, list[dict]] = rows.rows
        self.static: dict[str, list[dict]] = rows.static

    @property
    def entities(self) -> set[str]:
        return set(self.rows) | set(self.static)

    def column(self, entity: str, component: str) -> list:
        return [row[component] for row in self.rows[entity] if row.get(component) is not None]

    def by_seq(self, entity: str, timeline: str, component: str) -> dict[int, list]:
        return {row[timeline]: row[component] for row in self.rows[entity] if row.get(component) is not None}

    def text_log(self, entity: str) -> list[tuple[str, str]]:
        return [(row["TextLog:text"][0], row["TextLog:level"][0]) for row in self.rows[entity]]

    def transforms(self, entity: str, timeline: str) -> list[tuple[int, str, str, np.ndarray]]:
        """(time, parent, child, 4x4 in metres) per row, in time order."""
        out = []
        for row in self.rows[entity]:
            if row.get("Transform3D:child_frame") is None:
                continue  # another archetype on the same entity (its axes, its frame)
            out.append((row[timeline], row["Transform3D:parent_frame"][0], row["Transform3D:child_frame"][0],
                        matrix(row["Transform3D:translation"][0], row["Transform3D:quaternion"][0])))
        return sorted(out, key=lambda item: item[0])

    def static_transforms(self, entity: str = "/tf_static") -> dict[str, tuple[str, np.ndarray]]:
        """child -> (parent, 4x4 in metres)."""
        out = {}
        for row in self.static[entity]:
            for parent, child, t, q in zip(row["Transform3D:parent_frame"], row["Transform3D:child_frame"],
                                           row["Transform3D:translation"], row["Transform3D:quaternion"], strict=True):
                out[child] = (parent, matrix(t, q))
        return out


def matrix(translation, quaternion_xyzw) -> np.ndarray:
    x, y, z, w = quaternion_xyzw
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]  # fmt: skip
    T[:3, 3] = translation
    return T


def latest_at(transforms: list[tuple[int, str, str, np.ndarray]], at: int) -> dict[str, tuple[str, np.ndarray]]:
    """child -> (parent, pose) of the newest transform at or before `at`."""
    out = {}
    for time, parent, child, T in transforms:
        if time <= at:
            out[child] = (parent, T)
    return out


def compose(frames: dict[str, tuple[str, np.ndarray]], child: str, root: str) -> np.ndarray:
    """Pose of `child` in `root` through the parent chain (metres)."""
    T = np.eye(4)
    while child != root:
        parent, step = frames[child]
        T = step @ T
        child = parent
    return T
