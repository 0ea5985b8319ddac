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

from ..errors import MeasurementError
from ..io import read_toml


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
    """Read ``calibration.toml`` (see the module docstring)."""
    path = Path(path)
    data = read_toml(path, error=MeasurementError)
    cam = data.get("camera")
    if not isinstance(cam, dict):
        raise MeasurementError(f"{path}: missing table [camera]")
    allowed = {"mm_per_px", "origin_px", "rotation_deg", "y_down", "homography"}
    if set(cam) - allowed:
        raise MeasurementError(f"{path} [camera]: unknown key {sorted(set(cam) - allowed)[0]!r}")
    if "homography" in cam:
        H = np.asarray(cam["homography"], dtype=float)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-300:
            raise MeasurementError(f"{path} [camera]: homography must be an invertible 3 x 3 matrix")
        return Calibration(homography=tuple(map(tuple, H.tolist())))
    scale = cam.get("mm_per_px")
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale < 1e6:
        raise MeasurementError(f"{path} [camera]: mm_per_px = {scale!r} must be a number in (0, 1e6)")
    origin = cam.get("origin_px", [0.0, 0.0])
    if not (isinstance(origin, list) and len(origin) == 2 and all(_is_number(v) for v in origin)):
        raise MeasurementError(f"{path} [camera]: origin_px = {origin!r} must be two finite numbers [u0, v0]")
    rotation = cam.get("rotation_deg", 0.0)
    if not _is_number(rotation):
        raise MeasurementError(f"{path} [camera]: rotation_deg = {rotation!r} must be a finite number")
    y_down = cam.get("y_down", True)
    if not isinstance(y_down, bool):
        raise MeasurementError(f"{path} [camera]: y_down = {y_down!r} must be true or false (a TOML boolean)")
    return Calibration(float(scale), (float(origin[0]), float(origin[1])), float(rotation), y_down)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

