"""A plan as one header-only C99 file: its polynomials' coefficients and ``flatarm_plan_eval``.

``static inline void flatarm_plan_eval(double t, double q[], double dq[], double ddq[], double tau[])`` gives
every joint's angle, velocity and acceleration and the motors' torques at ``t`` (s) by Horner's rule on the plan's
own coefficients (in the normalised time ``v = 2 t / tf - 1``, as :class:`flatarm.planning.plans.Plan` evaluates them),
written as hexadecimal floating constants: C99 reads those exactly, while a decimal constant may be rounded to
either neighbour (C99 6.4.4.2).  Outside [0, tf] the arm is at rest: the start before, the end after, no velocity
or acceleration, the holding torque.

In a vertical plane the torques include gravity's, which is not a polynomial in time: ``cos`` of the links'
absolute angles times their first mass moments (:func:`flatarm.dynamics.gravity.gravity_torque`), evaluated in C
(link with ``-lm``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError
from ..base.io import write_text
from ..dynamics.gravity import gravity_torque
from .plan_export import Provenance, check_exportable

#: The include guard.
GUARD = "FLATARM_PLAN_H"


def _hex(x: float) -> str:
    """An exact C99 floating constant of ``x`` (``0x1.8p+1``), negative ones in parentheses for macros."""
    text = float(x).hex()
    return f"({text})" if text.startswith("-") else text


def _array(name: str, rows: np.ndarray) -> str:
    """``static const double name[R][C] = {...};`` (or one dimension for a vector), hexadecimal constants."""
    rows = np.asarray(rows, dtype=float)
    if rows.ndim == 1:
        return f"    static const double {name}[{rows.size}] = {{{', '.join(map(_hex, rows))}}};"
    body = ",\n".join("        {" + ", ".join(map(_hex, r)) + "}" for r in rows)
    return f"    static const double {name}[{rows.shape[0]}][{rows.shape[1]}] = {{\n{body}\n    }};"


def gravity_moments(plan, gravity_m_s2: float, links=None) -> np.ndarray:
    """``g * sum_i m_i l_ij`` (n,) (N m): gravity's torque on each absolute link angle is this times ``cos(theta_j)``.

    From :func:`flatarm.dynamics.gravity.gravity_torque` at the straight pose (all ``cos = 1``, g = 1), whose joint
    torques are the sums over the links beyond each joint.
    """

    links = links if links else plan.arm.links
    n = plan.arm.n_links
    if len(links) != n:
        raise FlatarmError(f"gravity = {gravity_m_s2:g} m/s^2 needs the masses of the arm's {n} links (an arm built "
                           f"from [[arm.links]]), got {len(links)}")
    suffix = gravity_torque(links, np.zeros((1, n)), 1.0)[0]
    return gravity_m_s2 * (suffix - np.append(suffix[1:], 0.0))


def _preamble(plan, provenance: Provenance, gravity_m_s2: float) -> list[str]:
    arm = plan.arm
    n, n_a = arm.n_links, arm.n_motors
    what = "the plan as polynomials, header-only C99".replace("*/", "* /")
    tau = (f"the motor torques the arm needs (N m), gravity {gravity_m_s2:g} m/s^2 included (vertical plane: "
           "cos of the link angles, link with -lm)") if gravity_m_s2 else \
        "the motor torques the arm needs (N m; horizontal plane)"
    lines = [provenance.line(what).replace("*/", "* /"), "",
             "void flatarm_plan_eval(double t, double q[FLATARM_N_JOINTS], double dq[FLATARM_N_JOINTS],",
             "                       double ddq[FLATARM_N_JOINTS], double tau[FLATARM_N_MOTORS])",
             f"  t: time from the start of the motion (s), tf = {plan.tf!r} s",
             f"  q, dq, ddq: joints 1..{n} (rad, rad/s, rad/s^2), the last {arm.n_passive} passive (elastic)",
             f"  tau: {tau}",
             ("  outside [0, tf] the arm is at rest: the start before, the end after, dq = ddq = 0, the holding "
              "torque; a NaN t gives NaN"),
             "polynomials in v = 2 t / tf - 1, ascending coefficients (exact hexadecimal doubles), Horner's rule",
             (f"damping model {plan.damping_model}; {n_a} motor joint(s), stiffness {list(arm.stiffness)} N m/rad, "
              f"damping {list(arm.damping)} N m s/rad")]
    return ["/* " + lines[0]] + [(" * " + line).rstrip() for line in lines[1:]] + [" */"]


def _gravity_function(moments: np.ndarray, n_a: int) -> list[str]:
    """``flatarm_add_gravity_(q, tau)``: ``tau_i += sum_{j >= i} moment_j cos(theta_j)`` for the motors."""
    return [
        "static inline void flatarm_add_gravity_(const double q[], double tau[])",
        "{",
        _array("moment", moments),
        "    double theta = 0.0, beyond = 0.0, link[FLATARM_N_JOINTS];",
        "    int j;",
        "    for (j = 0; j < FLATARM_N_JOINTS; ++j) {",
        "        theta += q[j];",
        "        link[j] = moment[j] * cos(theta);",
        "    }",
        "    for (j = FLATARM_N_JOINTS - 1; j >= 0; --j) {",
        "        beyond += link[j];",
        f"        if (j < {n_a}) tau[j] += beyond;",
        "    }",
        "}",
        "",
    ]


def c_source(plan, *, provenance: Provenance, gravity_m_s2: float = 0.0, links=None) -> str:
    """The text of the header (see the module docstring)."""
    check_exportable(plan)
    n, n_a = plan.arm.n_links, plan.arm.n_motors
    q_rows = [plan.q_poly(order) for order in range(3)]
    tau_rows = plan.torque_poly()
    out = _preamble(plan, provenance, gravity_m_s2)
    out += [f"#ifndef {GUARD}", f"#define {GUARD}", ""]
    out += ["#include <math.h>", ""] if gravity_m_s2 else []
    out += [f"#define FLATARM_N_JOINTS {n}", f"#define FLATARM_N_MOTORS {n_a}",
            f"#define FLATARM_TF {_hex(plan.tf)} /* s: {plan.tf!r} */",
            f"#define FLATARM_GRAVITY {_hex(gravity_m_s2)} /* m/s^2 along -y: {gravity_m_s2!r} */", ""]
    out += ["static inline double flatarm_horner_(const double c[], int count, double v)", "{",
            "    double sum = c[count - 1];", "    int k;",
            "    for (k = count - 2; k >= 0; --k) sum = sum * v + c[k];", "    return sum;", "}", ""]
    if gravity_m_s2:
        out += _gravity_function(gravity_moments(plan, gravity_m_s2, links), n_a)
    out += ["static inline void flatarm_plan_eval(double t, double q[], double dq[], double ddq[], double tau[])",
            "{"]
    out += [_array(name, rows) for name, rows in zip(("q_coef", "dq_coef", "ddq_coef"), q_rows)]
    out += [_array("tau_coef", tau_rows), _array("q_start", plan.q_start), _array("q_end", plan.q_end)]
    out += ["    int i;",
            "    if (t < 0.0 || t > FLATARM_TF) {",
            "        const double *rest = t < 0.0 ? q_start : q_end;",
            "        for (i = 0; i < FLATARM_N_JOINTS; ++i) {",
            "            q[i] = rest[i];", "            dq[i] = 0.0;", "            ddq[i] = 0.0;", "        }",
            "        for (i = 0; i < FLATARM_N_MOTORS; ++i) tau[i] = 0.0;",
            "    } else {",
            "        const double v = 2.0 * t / FLATARM_TF - 1.0;",
            "        for (i = 0; i < FLATARM_N_JOINTS; ++i) {",
            *[f"            {name}[i] = flatarm_horner_({name}_coef[i], {rows.shape[1]}, v);"
              for name, rows in zip(("q", "dq", "ddq"), q_rows)],
            "        }",
            ("        for (i = 0; i < FLATARM_N_MOTORS; ++i) "
             f"tau[i] = flatarm_horner_(tau_coef[i], {tau_rows.shape[1]}, v);"),
            "    }"]
    out += ["    flatarm_add_gravity_(q, tau);"] if gravity_m_s2 else []
    out += ["}", "", f"#endif /* {GUARD} */", ""]
    return "\n".join(out)


def write_c(path: str | Path, plan, *, provenance: Provenance, gravity_m_s2: float = 0.0, links=None) -> Path:
    """Write the plan as a header-only C99 file (:func:`c_source`), atomically.

    Parameters
    ----------
    path : path
    plan : Plan
        Of the exact damping model (:func:`flatarm.files.trajectory.check_exportable`).
    provenance : Provenance
    gravity_m_s2 : float
        Gravity along -y in a vertical plane (m/s^2); 0 in a horizontal one (no ``<math.h>``).
    links : sequence of LinkMass, optional
        The links gravity acts on (default the plan's arm's).

    Returns
    -------
    Path
    """
    return write_text(path, c_source(plan, provenance=provenance, gravity_m_s2=gravity_m_s2, links=links))
