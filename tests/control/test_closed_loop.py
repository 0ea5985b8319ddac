"""The sampled-data closed loop: against an independent simulation, the open loop at zero gain, and the physics
of quantisation, delay and saturation."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.control import ClosedLoopMotion, Controller, ControlSettings
from flatarm.dynamics.closed_form import ClosedFormMotion

#: The issue's torque limits (N m).
LIMITS = (0.7, 0.3)
#: Agreement with the independent sampled-data simulation (rad): the brief's; both integrate to ~1e-11.
INDEPENDENT_ATOL = 1e-8
#: Agreement of the ODE plant at zero gain with the closed form (rad): rtol 1e-10 per sample of a ~3 rad move,
#: over 900 samples; the closed form is exact to its rounding bound (1e-12 here).
ODE_OPEN_LOOP_ATOL = 1e-8
#: Span past tf of the loops compared with the independent simulation (s): the settling after tf included.
SHORT_AFTER = 0.3
#: Limits that the loop reaches on the soft arm (N m): the written-out saturation is exercised.
TIGHT_LIMITS = (0.6, 0.18)
#: How long the spring-estimating loop is compared (samples): that filter's early gains amplify a perturbation
#: of the state by up to 1e5 over 50-100 ms (the product of its transition matrices), so two simulations that
#: differ by rounding (1e-13 rad) read a different count somewhere after ~50 samples; up to then they agree.
SPRING_SAMPLES = 40


@pytest.fixture(scope="module")
def plan(paper):
    return flatarm.plan(paper)


@pytest.fixture(scope="module")
def controller(plan):
    return Controller(plan, limits=LIMITS)


def _soft(plan, fraction=0.7):
    return plan.arm.with_spring(fraction * plan.arm.stiffness[0])


def _torque_at(plan):
    """``torque(t) -> (m,)``: the plan's motor torques at one time (N m) by Horner's rule on its polynomials in the
    normalised time, zero outside [0, tf] where the plan rests: the plan's torque, evaluated apart from the plan's
    own (Vandermonde) evaluation, which it matches to rounding (2e-15 N m on the paper arm's 0.57 N m)."""
    rows = [[float(c) for c in row[::-1]] for row in plan.torque_poly()]  # highest power first

    def torque(t):
        v = 2.0 * t / plan.tf - 1.0
        if not -1.0 <= v <= 1.0:
            return np.zeros(len(rows))
        out = []
        for row in rows:
            acc = 0.0
            for coefficient in row:
                acc = acc * v + coefficient
            out.append(acc)
        return np.array(out)

    return torque


def _independent(plan, c, arm, samples, stiffening=0.0, limits=LIMITS):
    """The loop written out: encoders rounded to the count; the Kalman filter in the estimator's documented form
    (update, prediction with the spring errors' product term); the LQR law on (estimate, inputs in flight); the
    correction clipped so that tau_ff + u stays within the limits at nine probes of the sample it is applied in;
    then one solve_ivp of the real arm (eq. (1), a stiffening spring if asked) per sample.  States (samples+1, 2n)."""
    n, m, n_p, h = arm.n_links, arm.n_motors, arm.n_passive, c.period
    d, est = c.settings.delay_samples, c.estimator_model
    step = 2 * np.pi / 16384
    M_inv, K, C = np.linalg.inv(arm.mass_matrix), arm.stiffness_matrix, arm.damping_matrix
    spring, torque = np.asarray(arm.stiffness), _torque_at(plan)
    x, s, flight, limit = np.r_[plan.q_start, np.zeros(n)], np.zeros(est.size), np.zeros((d, m)), np.array(limits)
    out = [x]
    for k in range(samples):
        t = k * h
        y = np.round(x[:n] / step) * step
        s = s + est.L[min(k, len(est.L) - 1)] @ (y - plan.q([t])[0] - s[:n])
        if est.spring:  # the spring errors projected onto their bounds
            s[3 * n:] = np.clip(s[3 * n:], est.bounds[0], est.bounds[1])
        command = -c.gain(k) @ np.r_[s[:2 * n], flight.reshape(-1)]
        ff = plan.torque((k + d) * h + h * np.linspace(0, 1, 9))
        applied = flight[0].copy()
        flight = np.vstack([flight[1:], np.clip(command, -limit - ff.min(0), limit - ff.max(0))])
        i = min(k, len(est.F) - 1)
        product = np.zeros(est.size)
        if est.spring:  # the spring errors (dk, dc) acting on the estimated deviation
            dk, dc = s[3 * n:3 * n + n_p], s[3 * n + n_p:]
            product[:2 * n] = est.passive[i] @ (s[n - n_p:n] * dk + s[2 * n - n_p:2 * n] * dc)
        s = est.F[i] @ s + est.Gamma[i] @ applied - product

        def rhs(time, state, u=applied):
            q, dq = state[:n], state[n:]
            tau = -K @ q - C @ dq
            tau[n - n_p:] -= stiffening * spring * q[n - n_p:] ** 3
            tau[:m] += torque(time) + u
            return np.concatenate([dq, M_inv @ tau])

        x = solve_ivp(rhs, (t, t + h), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        out.append(x)
    return np.array(out)


@pytest.fixture(scope="module")
def plain(plan):
    """The controller with the plain Kalman filter (no spring errors in its state), at limits the loop reaches."""
    return Controller(plan, ControlSettings(estimate_spring=False), limits=TIGHT_LIMITS)


def _compare(plan, c, motion, reference, samples):
    t = np.arange(samples + 1) * c.period
    np.testing.assert_allclose(np.hstack(motion.state(t)), reference[: samples + 1], rtol=0, atol=INDEPENDENT_ATOL)


def test_exact_loop_matches_an_independent_sampled_simulation(plan, plain):
    arm = _soft(plan)
    motion = ClosedLoopMotion(plan, plain, arm=arm, t_after=SHORT_AFTER)
    _compare(plan, plain, motion, _independent(plan, plain, arm, motion.samples, limits=TIGHT_LIMITS), motion.samples)
    peak = np.abs(motion.motor_torque(np.linspace(0, plan.tf, 4001))).max(axis=0)
    assert peak[1] == pytest.approx(TIGHT_LIMITS[1], rel=1e-9)  # the written-out saturation was exercised


def test_spring_estimating_loop_matches_an_independent_simulation(plan, controller):
    arm = _soft(plan)
    motion = ClosedLoopMotion(plan, controller, arm=arm, t_after=0.0)
    _compare(plan, controller, motion, _independent(plan, controller, arm, SPRING_SAMPLES), SPRING_SAMPLES)
    assert np.abs(motion.loop.inputs[:SPRING_SAMPLES]).max() > 0.01  # the feedback acted


def test_integrated_loop_matches_an_independent_sampled_simulation(plan, plain):
    arm, beta = _soft(plan, 1.2), 0.5  # a stiffening spring: the plant integrated sample by sample
    motion = ClosedLoopMotion(plan, plain, arm=arm, t_after=0.05,
                              joint_torques={"stiffening_spring": {"beta_per_rad2": beta}})
    reference = _independent(plan, plain, arm, motion.samples, stiffening=beta, limits=TIGHT_LIMITS)
    _compare(plan, plain, motion, reference, motion.samples)


def test_zero_gain_is_the_open_loop(plan, controller):
    open_loop = controller.with_gains(np.zeros_like(controller.gains))
    arm = _soft(plan)
    exact = ClosedFormMotion(plan, arm=arm)
    t = np.linspace(0.0, plan.tf + SHORT_AFTER, 3001)
    motion = ClosedLoopMotion(plan, open_loop, arm=arm, t_after=SHORT_AFTER)
    bound = exact.error_bound + 1e-15
    np.testing.assert_allclose(motion.q(t), exact.q(t), rtol=0, atol=bound)
    np.testing.assert_allclose(motion.motor_torque(t), plan.torque(t), rtol=0, atol=1e-15)
    integrated = ClosedLoopMotion(plan, open_loop, arm=arm, t_after=SHORT_AFTER,  # the ODE plant, a null torque
                                  joint_torques={"stiffening_spring": {"beta_per_rad2": 0.0}})
    np.testing.assert_allclose(integrated.q(t), exact.q(t), rtol=0, atol=ODE_OPEN_LOOP_ATOL)


@pytest.fixture(scope="module")
def settled(plan, controller):
    """The default controller (16384 counts, one sample of delay, the issue's limits) on the arm 30 % soft, followed
    the default 1 s past tf: the run several tests below look at (one run: a loop is a function of its inputs)."""
    assert controller.settings == ControlSettings() and np.array_equal(controller.limits, LIMITS)
    return ClosedLoopMotion(plan, controller, arm=_soft(plan))


def test_the_loop_settles_what_the_open_loop_leaves_swinging(plan, settled):
    motion = settled
    assert motion.settle_time() < 0.3  # the goal at -30 %, measured: 0.28 s
    assert ClosedFormMotion(plan, arm=_soft(plan)).residual_amplitude > 1.0  # the open loop's swing after tf (rad)
    t = motion.t_end - np.linspace(0, 0.2, 201)
    assert np.abs(motion.q(t) - plan.q_end).max() < 1e-3


def _settle(plan, settings, fraction=0.7, limits=LIMITS, controller=None):
    c = Controller(plan, settings, limits=limits) if controller is None else controller
    return ClosedLoopMotion(plan, c, arm=_soft(plan, fraction))


def test_coarser_encoders_settle_later(plan, controller):
    fine = _settle(plan, None, 1.0, controller=controller)  # the default 16384 counts
    assert controller.settings.encoder_counts == 16384
    coarse = _settle(plan, ControlSettings(encoder_counts=1024), 1.0)
    assert fine.residual_amplitude < 1e-3 < coarse.residual_amplitude  # 16 times the count: a swing above 1 mrad
    assert fine.settle_time() < coarse.settle_time()


def test_more_delay_settles_later(plan, settled):
    assert settled.controller.settings.delay_samples == 1  # the default
    times = [_settle(plan, ControlSettings(delay_samples=0)).settle_time(), settled.settle_time(),
             _settle(plan, ControlSettings(delay_samples=4)).settle_time()]
    assert times[0] < times[1] < times[2]


def test_saturation_holds_the_torque_at_its_limit(plan, settled):
    free = _settle(plan, ControlSettings(), limits=None)
    t = np.linspace(0.0, free.t_end, 20001)
    assert np.abs(free.motor_torque(t)).max(axis=0)[1] > LIMITS[1]  # unlimited, the loop asks for more
    held = settled  # the same settings at the limits
    peak = np.abs(held.motor_torque(t)).max(axis=0)
    assert peak[1] == pytest.approx(LIMITS[1], rel=1e-9) and peak[0] <= LIMITS[0]


def test_one_time_evaluations_are_the_batch_of_ones_bit_for_bit(plan, vertical_paper):
    """The ODE plant's right-hand side asks the drive at one time (Drive.motor_torque_at, PlanAtTime): the same
    numbers as the plan's and the drive's own evaluation of a batch of one, to the last bit, inside the motion, at
    its ends, just past tf and after it (the loop's results are unchanged by the faster call)."""
    from flatarm.control.linearised import PlanAtTime, make_drive
    from flatarm.planning import plan as plan_of

    rng = np.random.default_rng(7)
    vertical = plan_of(vertical_paper)
    for p, g in ((plan, 0.0), (vertical, vertical_paper.gravity_m_s2)):
        ends = [0.0, -0.0, p.tf, np.nextafter(p.tf, 0.0), np.nextafter(p.tf, 1.0), p.tf + 0.5, -1e-3]
        times = np.r_[ends, rng.uniform(0.0, p.tf, 150), rng.uniform(p.tf, p.tf + 0.1, 20)]
        at = PlanAtTime(p)
        for t in times:
            for fast, own in ((at.torque(t), p.torque([t])[0]), (at.q(t), p.q([t])[0]), (at.q(t, 1), p.q([t], 1)[0])):
                assert np.array_equal(fast, own), t
        for kind, gains in (("torque", None), ("servo", SERVO_GAINS)):
            drive = make_drive(p, kind, servo_gains=gains, gravity_m_s2=g)
            for t in times:
                q, dq, u = rng.normal(size=3), rng.normal(size=3), rng.normal(size=2)
                own = drive.motor_torque([t], q[None], dq[None], u[None])[0]
                assert np.array_equal(drive.motor_torque_at(t, q, dq, u), own), (kind, g, t)
            rests = [t for t in times if drive.at_rest(t)]  # the plant holds the torque of a sample at rest
            assert len(rests) > 10 and min(rests) > p.tf
            assert all(np.array_equal(drive.feedforward_at(t), drive.feedforward([t + 3.0])[0]) for t in rests)


def _jacobian_state_by_state(arm, drive, t, x, torque_scale):
    """d(q, dq)'/d(x, u, force) (2n, 3n + m) at time t about the state x (2n,): central differences, one perturbed
    state at a time through the general chain's accelerations and the drive's torque on a batch of one (the loop
    plan_jacobians batches)."""
    from flatarm.control.linearised import JACOBIAN_STEP
    from flatarm.dynamics.gravity import accelerations

    n, m = arm.n_links, arm.n_motors
    point = np.concatenate([x, np.zeros(m + n)])
    scale = np.concatenate([np.maximum(np.abs(x), 1.0), np.full(m + n, torque_scale)])

    def rates(v):
        q, dq, u, force = np.split(v, np.cumsum([n, n, m]))
        tau = -arm.stiffness_matrix @ q - arm.damping_matrix @ dq + force
        tau[:m] += drive.motor_torque([t], q[None], dq[None], u[None])[0]
        return np.concatenate([dq, accelerations(drive.links, q, dq, tau, drive.g)])

    out = np.empty((2 * n, point.size))
    for j in range(point.size):
        hi, lo = point.copy(), point.copy()
        hi[j] += JACOBIAN_STEP * scale[j]
        lo[j] -= JACOBIAN_STEP * scale[j]
        out[:, j] = (rates(hi) - rates(lo)) / (hi[j] - lo[j])
    return out


def test_batched_jacobians_are_the_state_by_state_ones_bit_for_bit(vertical_paper):
    """plan_jacobians evaluates every perturbed state of the plan's samples at once: each state's numbers are those of
    its own evaluation (the same mass matrix, the same solve), so the model is the state-by-state one to the last
    bit, for the torque drive (the feed-forward with gravity's compensation) and the servo drive (its PD law)."""
    from flatarm.control.linearised import make_drive, plan_jacobians
    from flatarm.planning import plan as plan_of

    vertical = plan_of(vertical_paper)
    g = vertical_paper.gravity_m_s2
    times = np.r_[0.0, np.linspace(0.01, vertical.tf, 9), vertical.tf + 0.05]
    for kind, gains in (("torque", None), ("servo", SERVO_GAINS)):
        drive = make_drive(vertical, kind, servo_gains=gains, gravity_m_s2=g)
        A, B, G = plan_jacobians(vertical.arm, drive, times)
        scale = 1.0 if kind == "servo" else float(np.abs(drive.feedforward(times)).max())
        x_plan = np.hstack([vertical.q(times), vertical.q(times, 1)])  # the planned states, evaluated together
        for k, t in enumerate(times):
            np.testing.assert_array_equal(np.hstack([A[k], B[k], G[k]]),
                                          _jacobian_state_by_state(vertical.arm, drive, t, x_plan[k], scale))
        assert np.abs(A[:, 3:, :3]).max() > 1e-3  # gravity's pull on the pose is in the model


def test_controllers_of_one_plan_share_their_kalman_gains(plan):
    """The filter's gains depend on its model, noises and the plan's length, not on the limits: a controller without
    limits gets the array the limited one computed (kept read-only), which is the recursion's own result bit for bit;
    other encoders are another filter."""
    from flatarm.control.controller import MAX_GAIN_SETTLE_S
    from flatarm.control.estimator import kalman_gains, noise_covariances

    controller = Controller(plan, limits=LIMITS)  # built here, just before: the cache holds its gains (LRU)
    free = Controller(plan)
    kept = controller.estimator_model.L
    assert free.estimator_model.L is kept and not kept.flags.writeable
    W, R, P0 = noise_covariances(controller.G_d[-1], plan.arm, controller.encoders, controller.period, True)
    most = controller.motion_samples + int(MAX_GAIN_SETTLE_S / controller.period)
    fresh = kalman_gains(controller.estimator_model.F, W, R, P0, min_samples=controller.motion_samples + 1,
                         max_samples=most)
    assert np.array_equal(fresh.view(np.int64), kept.view(np.int64))
    coarse = Controller(plan, ControlSettings(encoder_counts=1024), limits=LIMITS)
    assert coarse.estimator_model.L.shape != kept.shape or not np.array_equal(coarse.estimator_model.L, kept)


def test_span_and_options_are_checked(plan, controller):
    motion = ClosedLoopMotion(plan, controller, t_after=0.01)
    with pytest.raises(FlatarmError, match=r"t must be within \[0, 0.61\] s"):
        motion.q([0.7])
    with pytest.raises(FlatarmError, match=r"t_after = 1000000.0 s at 1000 Hz is 1000000600 controller samples: at "
                                           "most 200000"):
        ClosedLoopMotion(plan, controller, t_after=1e6)
    with pytest.raises(FlatarmError, match="option 'drive' is not one of"):
        ClosedLoopMotion.from_options(plan, drive="servo")
    with pytest.raises(FlatarmError, match="give them or a controller, not both"):
        ClosedLoopMotion(plan, controller, limits=LIMITS)


#: PD gains of the servo drive in these tests (N m/rad, N m s/rad): a 5 Hz loop on each motor's own inertia.
SERVO_GAINS = ((9.67, 0.52), (0.431, 0.023))


def test_zero_gain_outer_loop_is_the_pd_servo(plan):
    from flatarm.dynamics.servo import PDServoMotion

    servo = Controller(plan, drive="servo", servo_gains=SERVO_GAINS)
    idle = servo.with_gains(np.zeros_like(servo.gains))
    arm = _soft(plan)
    exact = PDServoMotion(plan, kp=SERVO_GAINS[0], kd=SERVO_GAINS[1], arm=arm, t_after=0.1)
    t = np.linspace(0.0, plan.tf + 0.1, 2001)
    motion = ClosedLoopMotion(plan, idle, arm=arm, t_after=0.1)
    np.testing.assert_allclose(motion.q(t), exact.q(t), rtol=0, atol=1e-15)
    integrated = ClosedLoopMotion(plan, idle, arm=arm, t_after=0.1,  # the PD law written in the ODE plant
                                  joint_torques={"stiffening_spring": {"beta_per_rad2": 0.0}})
    np.testing.assert_allclose(integrated.q(t), exact.q(t), rtol=0, atol=ODE_OPEN_LOOP_ATOL)
    np.testing.assert_allclose(integrated.motor_torque(t), exact.motor_torque(t), rtol=0, atol=1e-7)


def test_outer_loop_settles_the_servo_within_its_torque_limits(plan):
    from flatarm.dynamics.servo import PDServoMotion

    servo = Controller(plan, drive="servo", servo_gains=SERVO_GAINS, limits=LIMITS)
    arm = _soft(plan)
    motion = ClosedLoopMotion(plan, servo, arm=arm)
    assert motion.settle_time() < 0.3  # measured 0.23 s; the PD servo alone swings 1.2 rad after tf
    assert PDServoMotion(plan, kp=SERVO_GAINS[0], kd=SERVO_GAINS[1], arm=arm).residual_amplitude > 1.0
    t = np.linspace(0.0, motion.t_end, 20001)
    peak = np.abs(motion.motor_torque(t)).max(axis=0)
    assert np.all(peak <= np.asarray(LIMITS) * (1 + 1e-12))  # the servo's torque clipped at the limit ...
    assert peak[1] == pytest.approx(LIMITS[1], rel=1e-12)  # ... which it reaches


def test_coulomb_friction_is_worked_into_the_dead_band(plan, controller):
    from flatarm.dynamics.ode import OdeMotion

    spec = {"coulomb_friction": {"torque_nm": 2e-4}}  # the spring holds a stuck joint within tau_c / k = 77 mrad
    motion = ClosedLoopMotion(plan, controller, joint_torques=spec)
    open_loop = OdeMotion(plan, joint_torques=spec, t_after=60.0)
    stuck = abs(open_loop.q([plan.tf + 60.0])[0, -1] - plan.q_end[-1])
    assert stuck > 0.02  # the open loop rests 31 mrad off, for good
    off = abs(motion.q([motion.t_end])[0, -1] - plan.q_end[-1])
    assert off < 0.1 * stuck  # the loop works the joint in by deflecting the spring past the friction (1.8 mrad)
    assert motion.settle_time() == float("inf")  # but it sticks and slips about the target: not within 1 mrad


def test_outer_loop_runs_to_its_last_sample_when_tf_is_between_samples(paper):
    """tf = 1.409035 s ends between two 1 ms samples: the PD servo's closed form must reach the last sample's end
    (2.410 s for t_after = 1 s), not stop at tf + t_after (2.409035 s), where it refused the last sample."""
    from flatarm.dynamics.servo import PDServoMotion
    from flatarm.planning import plan as plan_of

    scenario = paper.with_changes(tf=2 * paper.arm.natural_period)
    slow = plan_of(scenario)
    assert (slow.tf / 1e-3) % 1 > 0.01  # between samples
    servo = Controller(slow, drive="servo", servo_gains=SERVO_GAINS)
    idle = servo.with_gains(np.zeros_like(servo.gains))
    motion = ClosedLoopMotion(slow, idle, arm=_soft(slow), t_after=1.0)
    exact = PDServoMotion(slow, kp=SERVO_GAINS[0], kd=SERVO_GAINS[1], arm=_soft(slow), t_after=1.0)
    t = np.linspace(0.0, slow.tf + 1.0, 1001)
    np.testing.assert_allclose(motion.q(t), exact.q(t), rtol=0, atol=1e-15)  # zero gain: the PD servo exactly
