"""A plan's trajectory as files: CSV, a ROS 2 ``trajectory_msgs/msg/JointTrajectory`` as YAML and in an MCAP file.

Every format samples the plan itself (its polynomials, exact at any time) on one clock: ``k / rate`` for
``k = 0, 1, ...`` below ``tf``, then ``tf`` itself, so the last point is the end at rest.  The torques are those
the motors must give, gravity included in a vertical plane (:func:`flatarm.dynamics.gravity.drive_torque`, the torques
``export-torques`` writes).  Every file names flatarm's version, the scenario and the model
(:class:`Provenance`).

Only the exact damping model is exported (:func:`check_exportable`): the paper's first-order damper gives torques
that move the arm along another, non-polynomial path than the plan's, so no file could hold both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError
from ..base.extrema import max_abs
from ..base.io import atomic_path, write_text
from ..base.io import write_csv as write_table
from ..dynamics.gravity import drive_torque
from .cam_table import HERMITE_DIVISOR, MAX_SEGMENTS, hermite_table
from .plan_export import Provenance, check_exportable, joint_names

#: Sample rate of the sampled formats unless given (Hz).
DEFAULT_RATE_HZ = 100.0
#: Highest sample rate (Hz): a 1 us period, beyond any drive's cycle; it keeps ROS's nanosecond times distinct.
MAX_RATE_HZ = 1e6
#: Most samples in one file: 10 kHz for 10 s, beyond a controller's goal; writing them takes about 3 s.
MAX_SAMPLES = 100_000
#: A regular sample closer than this fraction of a period to tf is dropped: tf itself follows.
END_MARGIN = 1e-3
#: The message and the topic of ros2_control's JointTrajectoryController (its ``~/joint_trajectory`` subscription).
MESSAGE_TYPE = "trajectory_msgs/msg/JointTrajectory"
TOPIC = "/joint_trajectory_controller/joint_trajectory"
#: ROS 2 distribution whose message definitions serialise the MCAP message (JointTrajectory is the same in Jazzy).
ROS_DISTRIBUTION = "humble"


@dataclass(frozen=True)
class JointFrame:
    """A robot's joints as its model file has them: names from the base out, and ``q_file = signs (q - offsets)``.

    A model file whose chain is not straight at its zero, or whose hinge axes point the other way, has other
    angles than flatarm's (:class:`flatarm.files.chain.ImportedModel`); a trajectory for that robot must be in its
    own angles and under its own joint names.

    Attributes
    ----------
    names : tuple of str, length n
    offsets_rad : tuple of float, length n
        flatarm's angle at the file's zero (rad).
    signs : tuple of int, length n
        +1 where the file's axis is flatarm's, -1 where it is reversed.
    """

    names: tuple[str, ...]
    offsets_rad: tuple[float, ...]
    signs: tuple[int, ...]

    @classmethod
    def of(cls, model, n: int) -> JointFrame:
        """The frame of an imported model (``Scenario.model``), or flatarm's own (``joint1``.., straight at zero)."""
        if model is None:
            return cls(tuple(joint_names(n)), (0.0,) * n, (1,) * n)
        return cls(tuple(model.joint_names), tuple(model.zero_offsets_rad), tuple(model.axis_signs))

    @property
    def is_flatarms(self) -> bool:
        """True when the file's angles are flatarm's (zero offsets, the same axes)."""
        return not any(self.offsets_rad) and all(sign == 1 for sign in self.signs)

    def file_samples(self, q, dq, ddq, tau):
        """flatarm's samples (N, n) and torques (N, n_motors) in the file's angles and axes."""
        sign = np.asarray(self.signs, dtype=float)
        return (sign * (q - np.asarray(self.offsets_rad)), sign * dq, sign * ddq, sign[:tau.shape[1]] * tau)


def check_flatarm_frame(frame: JointFrame | None, fmt: str) -> None:
    """Refuse, in one line, a format that holds flatarm's angles only for a robot whose angles are others."""
    if frame is not None and not frame.is_flatarms:
        raise FlatarmError(f"--format {fmt} holds flatarm's joint angles, and the model file's zero is not flatarm's "
                           f"straight chain (offsets {list(frame.offsets_rad)} rad, axis signs {list(frame.signs)}): "
                           "use csv, ros2-yaml or mcap, which are written in the file's own angles")


def sample_times(tf: float, rate, *, name: str = "rate") -> np.ndarray:
    """Times (N,) (s): 0 and ``k / rate`` below ``tf`` (none within :data:`END_MARGIN` of a period of it), then ``tf``.

    Raises
    ------
    FlatarmError
        Unless ``0 < rate <= MAX_RATE_HZ`` and the samples are at most :data:`MAX_SAMPLES`.
    """
    number = isinstance(rate, (int, float, np.integer, np.floating)) and not isinstance(rate, bool)
    highest = min(MAX_RATE_HZ, MAX_SAMPLES / tf)
    if not (number and 0 < rate <= highest):
        raise FlatarmError(f"{name} = {rate!r} Hz must be in (0, {highest:.6g}] Hz: at most {MAX_RATE_HZ:g} Hz and "
                           f"{MAX_SAMPLES} samples over tf = {tf:g} s")
    regular = np.arange(math.ceil(tf * rate)) / rate
    keep = regular < tf - END_MARGIN / rate
    keep[0] = True  # the start, however slow the rate
    return np.append(regular[keep], tf)


def plan_samples(plan, t: np.ndarray, *, gravity_m_s2: float = 0.0, links=None):
    """Joint angles, velocities, accelerations (each (N, n)) and the motors' torques (N, n - m) at times ``t``.

    Units rad, rad/s, rad/s^2 and N m; the torques are :func:`flatarm.dynamics.gravity.drive_torque`'s (gravity
    ``gravity_m_s2`` along -y on ``links``, default the plan's arm's, when > 0).
    """

    torque = drive_torque(plan, g=gravity_m_s2, links=links or None)
    return plan.q(t), plan.q(t, 1), plan.q(t, 2), torque(t)


def _torque_note(gravity_m_s2: float) -> str:
    if gravity_m_s2:
        return (f"the motor torques the arm needs at its joints, gravity {gravity_m_s2:g} m/s^2 included (vertical "
                "plane; the holding torque at rest)")
    return "the motor torques the arm needs at its joints (horizontal plane: zero at rest)"


def write_csv(path: str | Path, plan, *, provenance: Provenance, rate: float = DEFAULT_RATE_HZ,
              gravity_m_s2: float = 0.0, links=None, frame: JointFrame | None = None) -> Path:
    """Every joint's angle, velocity and acceleration and the motors' torques at ``rate``, as CSV with units.

    Parameters
    ----------
    path : path
        The file, written atomically.
    plan : Plan
    provenance : Provenance
    rate : float
        Samples per second (Hz), see :func:`sample_times`.
    gravity_m_s2 : float
        Gravity along -y of a vertical plane (m/s^2); 0 in a horizontal one.
    links : sequence of LinkMass, optional
        The links gravity acts on (default the plan's arm's).
    frame : JointFrame, optional
        The robot's joints (default flatarm's own): the angles, rates and torques are written in its axes.

    Returns
    -------
    Path
    """
    check_exportable(plan)
    t = sample_times(plan.tf, rate)
    n = plan.arm.n_links
    frame = frame or JointFrame.of(None, n)
    q, dq, ddq, tau = frame.file_samples(*plan_samples(plan, t, gravity_m_s2=gravity_m_s2, links=links))
    cols = ["t [s]"] + [f"q{i + 1} [rad]" for i in range(n)] + [f"dq{i + 1} [rad/s]" for i in range(n)]
    cols += [f"ddq{i + 1} [rad/s^2]" for i in range(n)] + [f"tau{i + 1} [N m]" for i in range(plan.arm.n_motors)]
    comments = [provenance.line("the plan sampled: every joint's angle, velocity and acceleration, the motors' "
                                "torques"),
                (f"{len(t)} samples at {rate:g} Hz from 0, the last at tf = {plan.tf!r} s, the end; 12 significant "
                 "digits"),
                f"joints 1..{n} ({', '.join(frame.names)}); the last {plan.arm.n_passive} passive (elastic); tau: "
                f"{_torque_note(gravity_m_s2)}"]
    if not frame.is_flatarms:
        comments.append(f"angles in the model file's frame: q_file = {list(frame.signs)} "
                        f"(q - {list(frame.offsets_rad)})")
    return write_table(path, cols, np.column_stack([t, q, dq, ddq, tau]), comments=comments)


def joint_trajectory(plan, *, rate: float = DEFAULT_RATE_HZ, gravity_m_s2: float = 0.0, links=None,
                     frame: JointFrame | None = None) -> dict:
    """The motor joints' ``trajectory_msgs/msg/JointTrajectory`` as plain data (its fields, nested dicts and lists).

    Points at :func:`sample_times`, each time rounded to the message's whole nanoseconds and the plan
    evaluated at that rounded time, but the last: the plan at tf itself (its end, where a plan whose
    accelerations do not vanish at the ends has the left limit), stamped with the nearest nanosecond.
    ``header.stamp`` zero (a JointTrajectoryController starts such a trajectory on receipt).  The joints are
    ``frame``'s (default flatarm's ``joint1``..), in its angles and axes.
    """
    check_exportable(plan)
    ns = np.rint(sample_times(plan.tf, rate) * 1e9).astype(np.int64)
    at = ns / 1e9
    at[-1] = plan.tf
    frame = frame or JointFrame.of(None, plan.arm.n_links)
    q, dq, ddq, tau = frame.file_samples(*plan_samples(plan, at, gravity_m_s2=gravity_m_s2, links=links))
    n_a = plan.arm.n_motors
    fields = {"positions": q[:, :n_a], "velocities": dq[:, :n_a], "accelerations": ddq[:, :n_a], "effort": tau}
    rows = {key: value.tolist() for key, value in fields.items()}
    points = [{**{key: rows[key][k] for key in fields},
               "time_from_start": {"sec": int(ns[k] // 10 ** 9), "nanosec": int(ns[k] % 10 ** 9)}}
              for k in range(len(ns))]
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(frame.names[:n_a]), "points": points}


def _yaml_float(x: float) -> str:
    """``repr`` of a float that YAML 1.1 (PyYAML, ros2cli) and 1.2 both read as that float: ``1e-05`` -> ``1.0e-05``."""
    text = repr(float(x))
    return text.replace("e", ".0e") if "e" in text and "." not in text else text


def _yaml_text(message: dict, comments: list[str]) -> str:
    """The message as YAML (block mappings, flow sequences of numbers), after ``#`` comment lines."""
    flow = lambda values: "[" + ", ".join(_yaml_float(v) for v in values) + "]"
    stamp = message["header"]["stamp"]
    lines = [f"# {c}" for c in comments]
    lines += ["header:", f"  stamp: {{sec: {stamp['sec']}, nanosec: {stamp['nanosec']}}}", "  frame_id: ''",
              "joint_names: [" + ", ".join(message["joint_names"]) + "]", "points:"]
    for point in message["points"]:
        lines.append(f"- positions: {flow(point['positions'])}")
        lines += [f"  {key}: {flow(point[key])}" for key in ("velocities", "accelerations", "effort")]
        duration = point["time_from_start"]
        lines.append(f"  time_from_start: {{sec: {duration['sec']}, nanosec: {duration['nanosec']}}}")
    return "\n".join(lines) + "\n"


def interpolation_deviation(plan, message: dict) -> tuple[float, str]:
    """How far (rad) the quintic spline through ``message``'s points may be from the plan's motor joints, and how
    that was found (``"measured"``, or ``"bound"`` beyond :data:`flatarm.files.cam_table.MAX_SEGMENTS` points).

    The spline a JointTrajectoryController interpolates with when positions, velocities and accelerations
    are given (quintic segments continuous in all three): measured on the continuous functions, or the quintic
    Hermite bound ``max|q^(6)| h^6 / 46080`` of the longest interval.
    """

    times = np.array([p["time_from_start"]["sec"] * 10 ** 9 + p["time_from_start"]["nanosec"]
                      for p in message["points"]]) / 1e9
    times[-1] = plan.tf  # the last point holds the plan at tf
    if len(times) - 1 <= MAX_SEGMENTS:
        return float(np.max(hermite_table(plan, times).deviation)), "measured"
    sixth = float(np.max(max_abs(lambda t: plan.q(t, 6)[:, :plan.arm.n_motors], 0.0, plan.tf)))
    return sixth * float(np.max(np.diff(times))) ** 6 / HERMITE_DIVISOR, "bound"


def _comments(plan, provenance: Provenance, rate: float, gravity_m_s2: float, message: dict, what: str) -> list[str]:
    n_a = plan.arm.n_motors
    return [provenance.line(f"{MESSAGE_TYPE} of the motor joints {', '.join(message['joint_names'])}; {what}"),
            (f"{len(message['points'])} points at {rate:g} Hz from 0, the last at tf = {plan.tf!r} s, the end; "
             "positions rad, velocities rad/s, accelerations rad/s^2, effort N m"),
            (f"effort: {_torque_note(gravity_m_s2)}; the passive joints {n_a + 1}..{plan.arm.n_links} follow by their "
             "springs"),
            ("a quintic spline through the points (a JointTrajectoryController's, given positions, velocities and "
             "accelerations) is at most {:.3g} rad from the plan ({})".format(*interpolation_deviation(plan, message)))]


def write_ros2_yaml(path: str | Path, plan, *, provenance: Provenance, rate: float = DEFAULT_RATE_HZ,
                    gravity_m_s2: float = 0.0, links=None, frame: JointFrame | None = None) -> Path:
    """The motor joints' ``trajectory_msgs/msg/JointTrajectory`` as YAML, the form ``ros2 topic pub`` takes.

    Parameters as :func:`write_csv`; see :func:`joint_trajectory` for the points.  Publish with
    ``ros2 topic pub --once /joint_trajectory_controller/joint_trajectory trajectory_msgs/msg/JointTrajectory
    "$(cat FILE)"``.

    Returns
    -------
    Path
    """
    message = joint_trajectory(plan, rate=rate, gravity_m_s2=gravity_m_s2, links=links, frame=frame)
    comments = _comments(plan, provenance, rate, gravity_m_s2, message, "YAML of the message's fields")
    comments.append(f'publish: ros2 topic pub --once {TOPIC} {MESSAGE_TYPE} "$(cat {Path(path).name})"')
    return write_text(path, _yaml_text(message, comments))


def ros_message(message: dict, store):
    """``message`` (from :func:`joint_trajectory`) as a rosbags message object of ``store``'s JointTrajectory."""
    types = store.types
    time, duration = types["builtin_interfaces/msg/Time"], types["builtin_interfaces/msg/Duration"]
    point = types["trajectory_msgs/msg/JointTrajectoryPoint"]
    header = types["std_msgs/msg/Header"](stamp=time(**message["header"]["stamp"]),
                                          frame_id=message["header"]["frame_id"])
    points = [point(**{key: np.asarray(p[key], dtype=np.float64)
                       for key in ("positions", "velocities", "accelerations", "effort")},
                    time_from_start=duration(**p["time_from_start"])) for p in message["points"]]
    return types[MESSAGE_TYPE](header=header, joint_names=list(message["joint_names"]), points=points)


def write_mcap(path: str | Path, plan, *, provenance: Provenance, rate: float = DEFAULT_RATE_HZ,
               gravity_m_s2: float = 0.0, links=None, topic: str = TOPIC, frame: JointFrame | None = None) -> Path:
    """One JointTrajectory message (:func:`joint_trajectory`) on ``topic`` in a single MCAP file.

    Profile ``ros2``, the ``ros2msg`` schema of ROS 2 Humble's definition and the message CDR-serialised
    (rosbags), uncompressed, log time 0; a metadata record ``flatarm`` carries the provenance.  rosbags'
    readers and ``mcap.reader.make_reader`` open it without a ROS install.  Parameters as :func:`write_csv`.

    Returns
    -------
    Path
    """
    try:
        from mcap.writer import CompressionType, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise FlatarmError(f"the mcap format needs the 'ros' extra (pip install 'flatarm[ros]'): {exc}") from None
    message = joint_trajectory(plan, rate=rate, gravity_m_s2=gravity_m_s2, links=links, frame=frame)
    store = get_typestore(Stores(f"ros2_{ROS_DISTRIBUTION}"))
    data = bytes(store.serialize_cdr(ros_message(message, store), MESSAGE_TYPE))
    definition = store.generate_msgdef(MESSAGE_TYPE, ros_version=2)[0]
    notes = _comments(plan, provenance, rate, gravity_m_s2, message, f"one message on {topic}")
    with atomic_path(path) as tmp, open(tmp, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.NONE)
        writer.start(profile="ros2", library=f"flatarm {provenance.version}")
        schema = writer.register_schema(name=MESSAGE_TYPE, encoding="ros2msg", data=definition.encode())
        channel = writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
        writer.add_metadata("flatarm", {"version": provenance.version, "scenario": provenance.scenario,
                                        "model": provenance.model, "notes": "\n".join(notes)})
        writer.add_message(channel, log_time=0, data=data, publish_time=0)
        writer.finish()
    return Path(path)
