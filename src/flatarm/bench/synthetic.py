"""Synthetic measured runs of a one-motor arm, with the truth written beside them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import tomli_w

from ..base.errors import FlatarmError
from ..base.io import write_csv, write_json, write_text
from ..control import ClosedLoopMotion, Controller
from ..dynamics.simulation import ClosedFormMotion
from ..files.scenario_file import load_preset, scenario_to_toml
from ..model.kinematics import joint_positions, placed
from ..model.parameters import with_legacy_keys
from ..planning import plan
from .camera import Calibration
from .closed_loop import CONTROL_FILE, ClosedLoopSetup
from .runs import _arm_with

#: Frame rate of synthetic cameras (Hz).
CAMERA_FPS_DEFAULT = 100.0
#: Image centre (px) and rotation (deg) of the synthetic camera's calibration.
CAMERA_ORIGIN_PX = (1032.0, 772.0)
CAMERA_ROTATION_DEG = 1.5


def _free_motion(arm, deflection: float):
    """q(t) of a free oscillation: motor at 0, passive joint released from ``deflection`` at rest."""
    J, k, c = arm.link_inertias[-1], arm.stiffness[0], arm.damping[0]
    s = c / (2 * J)
    w = math.sqrt(k / J - s * s)

    def q(t):
        t = np.asarray(t, float)
        qp = deflection * np.exp(-s * t) * (np.cos(w * t) + s / w * np.sin(w * t))
        return np.column_stack([np.zeros_like(t), qp])

    return q


def synthesize(
    out: str | Path,
    *,
    seed: int = 0,
    scenario=None,
    tf: float | None = None,
    stiffness_error: float = 0.03,
    damping_error: float = 0.0,
    inertia_error: float = 0.0,
    t_after: float = 2.0,
    encoder_rate: float = 1000.0,
    counts_per_rev: int = 5000,
    fps: float = CAMERA_FPS_DEFAULT,
    mm_per_px: float = 0.30,
    pixel_noise: float = 0.5,
    drop_rate: float = 0.02,
    lost_marker_frames: int = 3,
    camera_offset: float = 0.0123,
    markers_link: tuple = ((0.02, 0.006), (0.05, -0.006), (0.075, 0.0)),
    free_deflection: float | None = None,
    closed_loop: ClosedLoopSetup | None = None,
) -> Path:
    """Write a synthetic measured run of the prototype, with the true parameters in ``truth.json``.

    The arm that "really" moves has its stiffness, damping and last-link
    inertia off the model's by the given relative errors; it is driven by the
    model's planned torques (what the bench does).  The encoder is quantised
    to ``counts_per_rev``; the camera runs at ``fps`` with a clock offset,
    Gaussian pixel noise of ``pixel_noise`` px at ``mm_per_px`` (the paper:
    about 0.30 mm per pixel), a fraction ``drop_rate`` of frames dropped and
    one marker lost for ``lost_marker_frames`` frames.  With
    ``free_deflection`` (rad) the run is a free oscillation instead: the
    motor held at 0 and the passive link released from that deflection at
    rest, recorded for ``t_after`` seconds.  With ``closed_loop`` the
    controller is in the loop (:class:`flatarm.control.ClosedLoopMotion` on the
    real arm: its own quantised encoders on every joint, its rate, delay and
    torque limit), and its settings are written to ``control.toml``
    (:mod:`flatarm.bench.closed_loop`).
    """

    rng = np.random.default_rng(seed)
    out = Path(out)
    nominal = scenario or load_preset("prototype")
    if tf is not None:
        nominal = nominal.with_changes(tf=tf)
    arm = nominal.arm
    if arm.n_motors != 1 or arm.n_passive != 1:  # checked before any file is written
        raise FlatarmError(f"synthetic runs are for a one-motor arm with one passive joint; scenario "
                           f"{nominal.name!r} has {arm.n_motors} motors and {arm.n_passive} passive joints")
    if closed_loop is not None and free_deflection is not None:
        raise FlatarmError("a synthetic run is closed-loop or a free oscillation, not both")
    true_arm = _arm_with(arm, arm.stiffness[0] * (1 + stiffness_error), arm.damping[0] * (1 + damping_error),
                         arm.link_inertias[-1] * (1 + inertia_error))
    if free_deflection is not None:
        motion_q, t_end = _free_motion(true_arm, float(free_deflection)), t_after
    elif closed_loop is not None:  # the controller built (and its settings checked) before any file is written
        planned = plan(nominal)
        controller = Controller(planned, closed_loop.settings, limits=closed_loop.torque_limit_nm)
        motion_q, t_end = ClosedLoopMotion(planned, controller, arm=true_arm, t_after=t_after).q, nominal.tf + t_after
    else:
        motion_q, t_end = ClosedFormMotion(plan(nominal), arm=true_arm).q, nominal.tf + t_after
    out.mkdir(parents=True, exist_ok=True)
    _write_encoder(out / "encoder.csv", motion_q, t_end, encoder_rate, counts_per_rev)
    calibration = Calibration(mm_per_px=mm_per_px, origin_px=CAMERA_ORIGIN_PX, rotation_deg=CAMERA_ROTATION_DEG)
    camera = dict(fps=fps, offset=camera_offset, drop_rate=drop_rate, pixel_noise=pixel_noise,
                  lost_marker_frames=lost_marker_frames)
    _write_markers(out / "markers.csv", rng, motion_q, t_end, arm, np.asarray(markers_link, float), calibration, camera)
    write_text(out / "calibration.toml", _toml({"camera": {"mm_per_px": mm_per_px, "origin_px": list(CAMERA_ORIGIN_PX),
                                                          "rotation_deg": CAMERA_ROTATION_DEG, "y_down": True}}))
    write_text(out / "arm.toml", scenario_to_toml(nominal))
    if closed_loop is not None:
        write_text(out / CONTROL_FILE, _toml(closed_loop.to_document()))
    run = {"scenario": "arm.toml", "encoder": "encoder.csv", "markers": "markers.csv",
           "calibration": "calibration.toml", "tf_s": nominal.tf}
    if free_deflection is not None:
        run["kind"] = "free"
    write_text(out / "run.toml", _toml({"run": run, "encoder": {"counts_per_rev": counts_per_rev},
                                        "markers": {"link": arm.n_links,
                                                    "positions_link_m": [list(p) for p in markers_link]},
                                        "timing": {"align": "xcorr"}}))
    truth = {"kind": "driven" if free_deflection is None else "free", "stiffness_nm_per_rad": true_arm.stiffness[0],
             "damping_nm_s_per_rad": true_arm.damping[0], "inertia_kg_m2": float(true_arm.link_inertias[-1]),
             "camera_offset_s": camera_offset, "nominal_stiffness_nm_per_rad": arm.stiffness[0],
             "nominal_damping_nm_s_per_rad": arm.damping[0], "seed": seed, "tf_s": nominal.tf,
             "pixel_noise_px": pixel_noise, "mm_per_px": mm_per_px, "fps": fps, "drop_rate": drop_rate,
             "counts_per_rev": counts_per_rev, **({"closed_loop": True} if closed_loop is not None else {})}
    write_json(out / "truth.json", with_legacy_keys(truth))
    return out


def _toml(doc: dict) -> str:

    return tomli_w.dumps(doc)


def _write_encoder(path: Path, motion_q, t_end: float, rate: float, counts_per_rev: int) -> None:
    """The motor angle sampled at ``rate`` and quantised to ``counts_per_rev``."""

    t = np.arange(0.0, t_end, 1.0 / rate)
    counts = np.round(motion_q(t)[:, 0] / (2 * math.pi) * counts_per_rev)
    write_csv(path, ["t [s]", "counts"], np.column_stack([t, counts]),
              comments=[f"synthetic encoder, {counts_per_rev} counts per revolution, {rate:g} Hz"])


def _write_markers(path: Path, rng, motion_q, t_end: float, arm, local: np.ndarray, calibration, camera: dict) -> None:
    """Three markers on the last link seen by a camera: its clock offset, dropped frames, noise, a lost marker."""

    t_cam = np.arange(camera["offset"], t_end, 1.0 / camera["fps"])
    t_cam = t_cam[rng.random(t_cam.size) >= camera["drop_rate"]]
    theta = np.cumsum(motion_q(np.clip(t_cam - camera["offset"], 0, None)), axis=1)
    joints = joint_positions(arm.lengths, theta)
    world = placed(local, theta[:, -1, None], joints[:, -2, None, :])
    px = calibration.to_pixels(world) + rng.normal(0.0, camera["pixel_noise"], world.shape)
    lost = camera["lost_marker_frames"]
    if lost:
        start = rng.integers(t_cam.size // 4, t_cam.size // 2)
        px[start:start + lost, 1] = np.nan
    cols = ["t [s]"] + [f"m{i}_{a} [px]" for i in (1, 2, 3) for a in ("u", "v")]
    write_csv(path, cols, np.column_stack([t_cam, px.reshape(len(t_cam), 6)]),
              comments=[f"synthetic camera, {camera['fps']:g} fps, {camera['pixel_noise']:g} px noise, "
                        "camera clock offset unknown"])


__all__ = ["CAMERA_FPS_DEFAULT", "synthesize"]
