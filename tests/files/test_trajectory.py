"""Trajectory files: CSV, ROS 2 JointTrajectory YAML and MCAP open with their standard readers and hold the plan.

The reference for positions is ``flatarm.simulate``: the closed-form response of eq. (1) to the plan's torques,
an independent computation of the motion the plan's polynomials describe.
"""

from pathlib import Path

import numpy as np
import pytest

import flatarm
from flatarm import simulate
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.gravity import drive_torque, joint_space_model, velocity_torque
from flatarm.files import trajectory
from flatarm.files.trajectory import Provenance, joint_trajectory, sample_times

from .plan_scenarios import SCENARIOS, four_link, scenario_named

#: Positions against ``simulate`` (rad): its closed form rounds to 1e-13 rad on these arms (its own error bound is
#: of that order), the YAML's decimal floats are exact (``repr``).
SIMULATE_ATOL = 1e-12
#: CSV values carry 12 significant digits: half a unit in the 12th digit, relative (the rows are the plan's own
#: evaluation at the same times, so nothing else differs).
CSV_RTOL = 5e-12
#: The inverse-dynamics residual of the CSV rows on the general Lagrangian model (N m), relative to the largest
#: torque: the 12-digit rows enter sums of products of order one.
RESIDUAL_RTOL = 1e-10

#: One evaluation of the plan against another of different length (rad): numpy's matrix product may round
#: differently with the array's shape, by a few eps times the coefficients' l1 norm (127 rad for the paper's q2).
EVAL_ATOL = 1e-13

PROVENANCE = Provenance("a scenario", "an arm", "9.9.9")


def _gravity(s):
    return dict(gravity_m_s2=s.gravity_m_s2, links=s.arm.links)


def _yaml_readers():
    import yaml
    from ruamel.yaml import YAML

    return {"PyYAML (YAML 1.1, ros2cli's)": yaml.safe_load, "ruamel.yaml (YAML 1.2)": YAML(typ="safe").load}


def _message_from_dict(store, typename, value):
    """A rosbags message of ``typename`` built from plain data by the type store's own field definitions:
    a field missing, extra or of the wrong kind raises."""
    from rosbags.interfaces import Nodetype

    fields = dict(store.fielddefs[typename][1])
    assert set(value) == set(fields), f"{typename}: fields {sorted(value)} != definition {sorted(fields)}"
    kwargs = {}
    for name, (kind, spec) in fields.items():
        if kind == Nodetype.NAME:
            kwargs[name] = _message_from_dict(store, spec, value[name])
        elif kind == Nodetype.SEQUENCE and spec[0][0] == Nodetype.NAME:
            kwargs[name] = [_message_from_dict(store, spec[0][1], v) for v in value[name]]
        elif kind == Nodetype.SEQUENCE and spec[0][1][0] == "float64":
            assert all(isinstance(v, float) for v in value[name]), f"{typename}.{name}: not all floats"
            kwargs[name] = np.array(value[name], dtype=np.float64)
        else:
            assert kind in (Nodetype.BASE, Nodetype.SEQUENCE), (typename, name, kind)
            kwargs[name] = value[name]
    return store.types[typename](**kwargs)


def _times(points):
    """Times (s) of the points: their whole nanoseconds, divided once (the nearest double to each)."""
    return np.array([p["time_from_start"]["sec"] * 10 ** 9 + p["time_from_start"]["nanosec"] for p in points]) / 1e9


# ----------------------------------------------------------------------------------------------------------- times
def test_samples_are_k_over_rate_then_tf():
    t = sample_times(0.6, 100.0)
    assert t.size == 61 and t[-1] == 0.6 and np.array_equal(t[:-1], np.arange(60) / 100.0)
    t = sample_times(0.6123, 100.0)  # tf between two ticks: the last interval is shorter
    assert t.size == 63 and t[-1] == 0.6123 and t[-2] == 0.61
    assert np.array_equal(sample_times(0.6, 1e-3), [0.0, 0.6])  # a period beyond tf keeps the start


@pytest.mark.parametrize("rate", [0.0, -100.0, float("nan"), float("inf"), 2e6, True, "100"])
def test_bad_rates_are_refused_naming_the_range(rate):
    with pytest.raises(FlatarmError, match=r"rate = .* Hz must be in \(0, 166667\] Hz"):  # 1e5 samples over 0.6 s
        sample_times(0.6, rate)


def test_too_many_samples_and_too_fast_rates_are_refused():
    with pytest.raises(FlatarmError, match=r"\(0, 50000\] Hz: at most 1e\+06 Hz and 100000 samples over tf = 2 s"):
        sample_times(2.0, 6e4)
    with pytest.raises(FlatarmError, match=r"\(0, 1e\+06\] Hz"):  # a short motion: the 1 us period is the limit
        sample_times(0.01, 2e6)


# ------------------------------------------------------------------------------------------------------------- CSV
@pytest.mark.parametrize("name", SCENARIOS)
def test_csv_rows_are_the_plan_and_the_torques_the_general_model_needs(name, request, tmp_path):
    """Every row's torques balance the general Lagrangian chain (gravity included in a vertical plane) at the
    row's q, dq, ddq: the efforts are what the arm needs, checked on a model other than the flat one."""
    scenario = scenario_named(name, request)
    plan = flatarm.plan(scenario)
    path = trajectory.write_csv(tmp_path / "plan.csv", plan, provenance=PROVENANCE, rate=250.0, **_gravity(scenario))
    text = path.read_text()
    assert text.startswith("# flatarm 9.9.9; scenario a scenario; model an arm;")
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=text.count("\n#") + 2)
    n, n_a = plan.arm.n_links, plan.arm.n_motors
    t, q, dq, ddq, tau = np.split(data, np.cumsum([1, n, n, n]), axis=1)
    np.testing.assert_array_equal(t[:, 0], sample_times(plan.tf, 250.0))
    for got, order in ((q, 0), (dq, 1), (ddq, 2)):
        want = plan.q(t[:, 0], order)
        assert np.all(np.abs(got - want) <= CSV_RTOL * np.abs(want))  # digits of each value, however small
    links = scenario.arm.links if scenario.gravity_m_s2 else None
    if links:
        M, S, G = joint_space_model(links, q, scenario.gravity_m_s2)
        need = np.einsum("nij,nj->ni", M, ddq) + velocity_torque(S, dq) + G
    else:
        need = ddq @ plan.arm.mass_matrix.T
    need += q @ plan.arm.stiffness_matrix.T + dq @ plan.arm.damping_matrix.T
    applied = np.zeros_like(need)
    applied[:, :n_a] = tau
    assert np.abs(need - applied).max() <= RESIDUAL_RTOL * np.abs(tau).max()
    assert ("gravity 9.80665 m/s^2 included" in text) == bool(scenario.gravity_m_s2)


# ----------------------------------------------------------------------------------------------------------- YAML
@pytest.mark.parametrize("name", SCENARIOS)
def test_ros2_yaml_is_a_joint_trajectory_whose_positions_are_simulates(name, request, tmp_path):
    from rosbags.typesys import Stores, get_typestore

    scenario = scenario_named(name, request)
    plan = flatarm.plan(scenario)
    path = trajectory.write_ros2_yaml(tmp_path / "plan.yaml", plan, provenance=PROVENANCE, **_gravity(scenario))
    docs = {name: read(path.read_text()) for name, read in _yaml_readers().items()}
    first, second = docs.values()
    assert first == second  # YAML 1.1 and 1.2 read the same numbers (no '1e-05' read as a string by one of them)
    message = first
    n_a = plan.arm.n_motors
    assert message["joint_names"] == [f"joint{i + 1}" for i in range(n_a)]
    assert message["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    for distro in (Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY):  # the message definition takes it as it is
        store = get_typestore(distro)
        built = _message_from_dict(store, "trajectory_msgs/msg/JointTrajectory", message)
        again = store.deserialize_cdr(store.serialize_cdr(built, built.__msgtype__), built.__msgtype__)
        np.testing.assert_array_equal(again.points[-1].positions, message["points"][-1]["positions"])
    points = message["points"]
    t = _times(points)
    assert t[0] == 0.0 and t[-1] >= plan.tf and len(points) == int(np.ceil(plan.tf * 100)) + 1
    assert np.all(np.diff(t) > 0)
    positions = np.array([p["positions"] for p in points])
    assert np.abs(positions - simulate(plan, t=t).q[:, :n_a]).max() <= SIMULATE_ATOL
    at = np.append(t[:-1], plan.tf)  # the last point is the plan's end, stamped with the nearest nanosecond
    np.testing.assert_array_equal(positions, plan.q(at)[:, :n_a])  # exact decimal numbers: the plan, bit for bit
    np.testing.assert_array_equal([p["accelerations"] for p in points], plan.q(at, 2)[:, :n_a])
    effort = drive_torque(plan, g=scenario.gravity_m_s2, links=scenario.arm.links)(at)
    np.testing.assert_array_equal([p["effort"] for p in points], effort)
    assert np.abs(positions[-1] - plan.q_end[:n_a]).max() <= SIMULATE_ATOL  # the target


def test_yaml_floats_read_as_floats_in_yaml_1_1():
    import yaml

    for x in (1e-05, -2.5e-300, 1e16, 0.0, -0.0, 3.0):
        value = yaml.safe_load(trajectory._yaml_float(x))
        assert isinstance(value, float) and value == x


def test_a_tf_off_the_nanosecond_grid_ends_with_the_plans_end(paper):
    plan = flatarm.plan(paper.with_changes(tf=0.6000000004))
    points = joint_trajectory(plan)["points"]
    assert points[-1]["time_from_start"] == {"sec": 0, "nanosec": 600000000}  # the nearest nanosecond
    np.testing.assert_allclose(points[-1]["positions"], plan.q(np.array([plan.tf]))[0, :2], rtol=0, atol=EVAL_ATOL)


# ----------------------------------------------------------------------------------------------------------- MCAP
@pytest.mark.parametrize("name", SCENARIOS)
def test_mcap_opens_with_rosbags_and_mcap_and_holds_the_yaml_message(name, request, tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    scenario = scenario_named(name, request)
    plan = flatarm.plan(scenario)
    path = trajectory.write_mcap(tmp_path / "plan.mcap", plan, provenance=PROVENANCE, **_gravity(scenario))
    messages = []
    with AnyReader([path]) as reader:  # no type store given: the types come from the file's ros2msg schema
        (connection,) = reader.connections
        assert (connection.topic, connection.msgtype) == (trajectory.TOPIC, trajectory.MESSAGE_TYPE)
        messages += [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    with Reader(path) as reader:
        assert reader.message_count == 1
    store = get_typestore(Stores.ROS2_JAZZY)
    with path.open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        (meta,) = list(reader.iter_metadata())
        assert meta.metadata["scenario"] == "a scenario" and meta.metadata["model"] == "an arm"
        assert meta.metadata["version"] == "9.9.9"
        for schema, channel, record in reader.iter_messages():
            assert (schema.encoding, channel.message_encoding) == ("ros2msg", "cdr")
            messages.append(store.deserialize_cdr(record.data, schema.name))
    assert len(messages) == 2
    t = np.array([p.time_from_start.sec * 10 ** 9 + p.time_from_start.nanosec for p in messages[0].points]) / 1e9
    want = joint_trajectory(plan, **_gravity(scenario))
    np.testing.assert_array_equal(t, _times(want["points"]))
    n_a = plan.arm.n_motors
    for message in messages:
        positions = np.array([p.positions for p in message.points])
        assert np.abs(positions - simulate(plan, t=t).q[:, :n_a]).max() <= SIMULATE_ATOL
        np.testing.assert_array_equal(positions, [p["positions"] for p in want["points"]])
        np.testing.assert_array_equal([p.effort for p in message.points], [p["effort"] for p in want["points"]])
        assert list(message.joint_names) == want["joint_names"]


# ------------------------------------------------------------------------------------------------- every format
WRITERS = ("write_csv", "write_ros2_yaml", "write_mcap")


@pytest.mark.parametrize("writer", WRITERS)
def test_the_paper_damping_model_is_refused_and_nothing_written(paper, tmp_path, writer):
    plan = flatarm.plan(paper.with_changes(damping_model="paper"))
    with pytest.raises(FlatarmError, match=r"damping_model = 'paper'.* rad from the plan's end at tf"):
        getattr(trajectory, writer)(tmp_path / "plan", plan, provenance=PROVENANCE)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("writer", WRITERS)
def test_a_failed_write_leaves_the_old_file(paper, tmp_path, writer):
    old = tmp_path / "plan"
    old.write_text("old")
    with pytest.raises(FlatarmError):
        getattr(trajectory, writer)(old, flatarm.plan(paper), provenance=PROVENANCE, rate=0.0)
    assert old.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["plan"]


def test_the_yaml_names_its_provenance_and_how_to_publish(paper, tmp_path):
    text = trajectory.write_ros2_yaml(tmp_path / "p.yaml", flatarm.plan(paper), provenance=PROVENANCE).read_text()
    assert text.splitlines()[0].startswith("# flatarm 9.9.9; scenario a scenario; model an arm; "
                                           "trajectory_msgs/msg/JointTrajectory of the motor joints joint1, joint2")
    assert 'ros2 topic pub --once /joint_trajectory_controller/joint_trajectory' in text
    spline = float(text.split("is at most ")[1].split(" rad")[0])
    assert 0 < spline < 1e-7 and "rad from the plan (measured)" in text  # the Hermite bound: 1.3e-8 rad on q2


def test_many_points_give_the_hermite_bound_of_the_spline(paper, monkeypatch):
    plan = flatarm.plan(paper)
    message = joint_trajectory(plan)
    measured, how = trajectory.interpolation_deviation(plan, message)
    monkeypatch.setattr(trajectory, "MAX_SEGMENTS", 10)  # cam_table's limit, as trajectory reads it
    bound, bound_how = trajectory.interpolation_deviation(plan, message)
    assert (how, bound_how) == ("measured", "bound") and measured <= bound <= 1.2 * measured


def test_four_link_exports_its_two_motors(paper, tmp_path):
    plan = flatarm.plan(four_link(paper))
    message = joint_trajectory(plan)
    assert message["joint_names"] == ["joint1", "joint2"] and len(message["points"][0]["effort"]) == 2
    assert Path(trajectory.write_csv(tmp_path / "f.csv", plan, provenance=PROVENANCE)).read_text().count("ddq") == 4
