"""A model file's link geometry projected onto the plane of motion, as flatarm outlines.

Each shape (box, sphere, ellipsoid, cylinder, capsule, mesh) is projected along the joint axes onto the plane
and replaced by the convex hull of its projection; round shapes by a circumscribed polygon of
:data:`ROUND_SIDES` sides, so that the outline contains the shape (it is at most ``1 / cos(pi / ROUND_SIDES) - 1``
= 0.5 % larger).  A link's outline is the union of its shapes' hulls when that is one polygon, else the convex hull
of them all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from ..model.arm import Outline

#: Sides of the polygon circumscribed about a round shape's projection.
ROUND_SIDES = 32
#: Shape kinds and the sizes they take (the file's own units, m): full box sides; radii; radius and full
#: length of the cylindrical part (cylinder, capsule; axis z of the shape frame); mesh vertices apart.
KINDS = {"box": 3, "sphere": 1, "ellipsoid": 3, "cylinder": 2, "capsule": 2, "mesh": 0}


@dataclass(frozen=True)
class Shape:
    """One geometric shape of a link, in its body's frame.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    size : tuple of float
        The sizes :data:`KINDS` describes (m).
    pose : numpy.ndarray, shape (4, 4)
        The shape's frame in the body frame.
    collision : bool
        A collision shape (True) or a visual one.
    vertices : numpy.ndarray or None, shape (k, 3)
        A mesh's vertices in the shape frame, scaled (m).
    """

    kind: str
    size: tuple
    pose: np.ndarray
    collision: bool
    vertices: np.ndarray | None = None


def _circle() -> np.ndarray:
    """Unit circle points, circumscribed: shape (ROUND_SIDES, 2)."""
    phi = 2 * np.pi * np.arange(ROUND_SIDES) / ROUND_SIDES
    return np.column_stack([np.cos(phi), np.sin(phi)]) / np.cos(np.pi / ROUND_SIDES)


def _ellipse(M: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Boundary points (circumscribed) of the image ``centre + M u``, ``|u| <= 1``, of the unit ball; M (2, k)."""
    w, V = np.linalg.eigh(M @ M.T)
    return centre + _circle() @ (V * np.sqrt(np.clip(w, 0.0, None))).T


def projected_points(shape: Shape, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Points whose convex hull contains the projection of ``shape``, shape (k, 2) (m).

    Parameters
    ----------
    A, b : numpy.ndarray, shapes (2, 3) and (2,)
        The affine map from the body frame to the link's plane coordinates: ``y = A x + b``.
    """
    B, c = A @ shape.pose[:3, :3], A @ shape.pose[:3, 3] + b  # the shape frame to the plane
    size = np.asarray(shape.size, dtype=float)
    if shape.kind == "box":
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size / 2
        return corners @ B.T + c
    if shape.kind in ("sphere", "ellipsoid"):
        return _ellipse(B * (size if shape.kind == "ellipsoid" else size[0]), c)
    if shape.kind == "cylinder":
        r, h = size[0], size[1] / 2
        ends = [c + z * B[:, 2] for z in (-h, h)]
        return np.vstack([_ellipse(B[:, :2] * r, e) for e in ends])
    if shape.kind == "capsule":
        r, h = size[0], size[1] / 2
        return np.vstack([_ellipse(B * r, c + z * B[:, 2]) for z in (-h, h)])
    return shape.vertices @ B.T + c


def outline_of(point_sets) -> Outline | None:
    """The outline of shapes given by their projected points (:func:`projected_points`, each (k, 2)), or None."""

    hulls = [shapely.MultiPoint(points).convex_hull for points in point_sets]
    if not hulls:
        return None
    union = shapely.union_all(hulls)
    if not isinstance(union, shapely.Polygon):
        union = union.convex_hull
    if isinstance(union, shapely.Polygon) and union.area > 0:
        points = np.asarray(union.simplify(0.0).exterior.coords)[:-1]
        return Outline(tuple(map(tuple, points.tolist())))
    points = np.asarray(shapely.get_coordinates(union))  # a flat projection: the segment between its extremes
    if len(points) < 2:
        return None
    d = points - points.mean(axis=0)
    s = d @ np.linalg.svd(d, full_matrices=False)[2][0]
    ends = points[[int(np.argmin(s)), int(np.argmax(s))]]
    return Outline(tuple(map(tuple, ends.tolist()))) if np.ptp(s) > 0 else None
