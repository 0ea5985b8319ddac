"""Figures of a closed-loop study (``flatarm control --out``): settle time against the arm's error, and settling.

Both take results only (the summary of
:meth:`flatarm.analysis.closed_loop_study.ClosedLoopStudy.summary` and its
``settling_curves``), never motions.  One panel per error the study varies
(the stiffness's, the damping's).
"""

from __future__ import annotations

import numpy as np

#: Where a motion that has not settled within its span is drawn (an open marker), relative to the largest settle
#: time found.
UNSETTLED_MARK = 1.5
#: Smallest error drawn on the log axis (rad): a joint exactly on target.
ERROR_FLOOR = 1e-9
#: Below this the settle-time axis is linear (s), so that a settle time of 0 (within the tolerance from tf on) shows.
SETTLE_LINEAR_S = 0.01


def _panels(summary: dict) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(error name, case indices, errors in %)`` of each error the study varies, in the summary's order."""
    varied = np.asarray(summary["varied"])
    out = []
    for name in ("stiffness", "damping"):
        index = np.flatnonzero(varied == name)
        if index.size:
            out.append((name, index, np.asarray(summary[f"{name}_error"], dtype=float)[index] * 100))
    return out


def settle_time_figure(summary: dict, title: str = "Settle time after tf against the real arm's error"):
    """Settle time (s, logarithmic above :data:`SETTLE_LINEAR_S`) of the closed loop and of the open loop beside
    it, per error of the real arm; a case that has not settled within its span is an open marker at the top."""
    from . import _COLORS, _plt

    plt = _plt()
    panels = _panels(summary)
    fig, axes = plt.subplots(1, len(panels), figsize=(7 * len(panels), 4.5), squeeze=False)
    found = [v for key in ("settle_time_s", "open_loop_settle_time_s") for v in summary[key]
             if v is not None and np.isfinite(v) and v > 0]
    top = UNSETTLED_MARK * max(found, default=1.0)
    for ax, (name, index, errors) in zip(axes[0], panels, strict=True):
        for i, (key, label) in enumerate((("settle_time_s", "closed loop"), ("open_loop_settle_time_s", "open loop"))):
            values = np.array([np.inf if v is None else v for v in summary[key]], dtype=float)[index]
            settled, color = np.isfinite(values), _COLORS[i % len(_COLORS)]
            ax.plot(errors[settled], values[settled], "-o", ms=3, color=color, label=label)
            if np.any(~settled):
                ax.plot(errors[~settled], np.full(int((~settled).sum()), top), "o", mfc="none", color=color,
                        label=f"{label}: not settled in its span")
        ax.set_yscale("symlog", linthresh=SETTLE_LINEAR_S)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel(f"{name} error of the real arm (%)")
        ax.set_ylabel(f"settle time to {summary['settle_tolerance_rad']:g} rad after tf (s)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def settling_figure(summary: dict, t, closed, open_, title: str = "Largest joint error after tf"):
    """``max_j |q_j - q_end,j|`` (rad, log scale) against the time after tf, closed loop (solid) and open loop
    (dotted) of each case, the settle tolerance marked: ``t`` (N,), ``closed`` and ``open_`` (cases, N)."""
    from . import _COLORS, _plt

    plt = _plt()
    panels = _panels(summary)
    fig, axes = plt.subplots(1, len(panels), figsize=(7 * len(panels), 4.5), squeeze=False)
    after = np.asarray(t) - summary["tf_s"]
    for ax, (name, index, errors) in zip(axes[0], panels, strict=True):
        for i, (case, e) in enumerate(zip(index, errors, strict=True)):
            color = _COLORS[i % len(_COLORS)]
            ax.plot(after, np.maximum(closed[case], ERROR_FLOOR), "-", lw=1.2, color=color, label=f"{e:+.0f} %")
            ax.plot(after, np.maximum(open_[case], ERROR_FLOOR), ":", lw=0.8, color=color)
        ax.axhline(summary["settle_tolerance_rad"], color="black", ls="--", lw=1, label="tolerance")
        ax.set_yscale("log")
        ax.set_xlabel("time after tf (s)")
        ax.set_ylabel("largest |q - q_end| over the joints (rad)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2, title=f"{name} error: closed loop (solid), open (dotted)", title_fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


__all__ = ["settle_time_figure", "settling_figure"]
