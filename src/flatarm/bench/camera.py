"""Camera calibration: pixels to work-cell coordinates.

``calibration.toml``: ``[camera] mm_per_px, origin_px = [u0, v0], rotation_deg,
y_down = true`` (x = mm_per_px (u - u0), y = -mm_per_px (v - v0), then rotated),
or ``homography = [[...], [...], [...]]`` mapping (u, v, 1) to (x, y, w) in mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import MeasurementError
from ..base.io import read_toml
from ..files.schema import CalibrationFile, validated


@dataclass(frozen=True)
class Calibration:
    """Pixel to work-cell transform of the camera (mm)."""

    mm_per_px: float = 1.0
    origin_px: tuple[float, float] = (0.0, 0.0)
    rotation_deg: float = 0.0
    y_down: bool = True
    homography: tuple | None = None

    def to_world_m(self, uv: np.ndarray) -> np.ndarray:
        """Pixel coordinates (..., 2) to work-cell metres (..., 2)."""
        uv = np.asarray(uv, dtype=float)
        if self.homography is not None:
            H = np.asarray(self.homography, dtype=float)
            h = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1) @ H.T
            return h[..., :2] / h[..., 2:3] * 1e-3
        x = (uv[..., 0] - self.origin_px[0]) * self.mm_per_px
        y = (uv[..., 1] - self.origin_px[1]) * self.mm_per_px * (-1.0 if self.y_down else 1.0)
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        return np.stack([c * x - s * y, s * x + c * y], axis=-1) * 1e-3

    def to_pixels(self, xy_m: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_world_m` (no homography)."""
        if self.homography is not None:
            H = np.linalg.inv(np.asarray(self.homography, dtype=float))
            xy = np.asarray(xy_m) * 1e3
            h = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1) @ H.T
            return h[..., :2] / h[..., 2:3]
        xy = np.asarray(xy_m, dtype=float) * 1e3
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        x, y = c * xy[..., 0] + s * xy[..., 1], -s * xy[..., 0] + c * xy[..., 1]
        u = x / self.mm_per_px + self.origin_px[0]
        v = y / self.mm_per_px * (-1.0 if self.y_down else 1.0) + self.origin_px[1]
        return np.stack([u, v], axis=-1)


def read_calibration(path: str | Path) -> Calibration:
    """Read ``calibration.toml`` (see the module docstring), validated by
    :class:`flatarm.files.schema.CalibrationFile`."""
    path = Path(path)
    cam = validated(CalibrationFile, read_toml(path, error=MeasurementError), where=str(path),
                    error=MeasurementError).camera
    if cam.homography is not None:
        H = np.asarray(cam.homography, dtype=float)
        if abs(np.linalg.det(H)) < 1e-300:
            raise MeasurementError(f"{path} [camera]: homography must be an invertible 3 x 3 matrix")
        return Calibration(homography=tuple(map(tuple, H.tolist())))
    return Calibration(cam.mm_per_px, tuple(cam.origin_px), cam.rotation_deg, cam.y_down)
