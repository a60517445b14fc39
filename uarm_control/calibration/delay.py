"""The command delay of a recorded rig, measured from its bags: how many periods pass between a
command and the torque it produces.

The command stamped with state k is applied over period k and reported in the effort of state
k + 1 by a rig without delay, in that of state k + 1 + d with d periods of delay. The estimate is
the d ∈ 0 … ``max_delay`` that maximizes the correlation between the recorded commands and the
recorded efforts d + 1 samples later, over the joints whose command varies. It reads the rig's
own input and output, so it needs no model; a closed-loop rerun cannot resolve delays this short
(measured: 0–18 ms change the position and effort misfit by less than the noise realization does,
since the loops cross over at 5–30 rad/s; docs/assumptions.md, C4).
"""
from __future__ import annotations

import numpy as np

from ..contract import COMMANDS
from ..scoring.bagdata import BagError, RunData

__all__ = ["estimate_command_delay"]


def estimate_command_delay(run: RunData, max_delay: int = 20) -> tuple[int, float]:
    """``(d, correlation)`` of ``run`` (a bag with stamped commands; see the module docstring).

    Raises
    ------
    BagError
        The bag has no stamped commands, or no joint's command varies.
    """
    if run.command is None:
        raise BagError(f"{run.bag}: no stamped {COMMANDS} to measure the delay from")
    command, effort = run.command, run.effort
    varying = [j for j in range(command.shape[1])
               if np.nanstd(command[:, j]) > 1e-9 and np.nanstd(effort[:, j]) > 1e-9]
    if not varying:
        raise BagError(f"{run.bag}: no joint's command varies; the delay cannot be measured")
    best, best_corr = 0, -np.inf
    for d in range(max_delay + 1):
        shift = d + 1
        c, e = command[:-shift, varying], effort[shift:, varying]
        ok = np.isfinite(c) & np.isfinite(e)
        corr = []
        for j in range(len(varying)):
            x, y = c[ok[:, j], j], e[ok[:, j], j]
            if x.size > 10 and x.std() > 0 and y.std() > 0:
                corr.append(float(np.corrcoef(x, y)[0, 1]))
        if corr and np.mean(corr) > best_corr:
            best, best_corr = d, float(np.mean(corr))
    return best, best_corr
