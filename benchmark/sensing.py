"""Sonar returns (Eqs. 4-6): one Bernoulli draw per AUV per cell of its detection area."""

from __future__ import annotations

import functools

import numpy as np


@functools.cache
def _filled(n_agents: int, n_cells: int, value: float) -> np.ndarray:
    """A read-only ``(A, C)`` array of ``value``; copying it is cheaper than ``np.full`` each step."""
    filled = np.full((n_agents, n_cells), value)
    filled.flags.writeable = False
    return filled


def detection_probability(
    auv_target_dist: np.ndarray,
    target_cells: np.ndarray,
    n_cells: int,
    sonar_radius: float,
    p_detect: float,
    p_false: float,
    model: str,
) -> np.ndarray:
    """``P(D=1)`` for every AUV and cell, ``(A, C)`` (Eq. 6).

    A cell holding targets returns ``P_D(d)`` with ``d`` the distance from the AUV to the
    nearest of them: ``exp(-d / R_s)`` for ``model="exponential"`` (the paper), or the
    nominal ``P_D`` for ``"constant"``. Empty cells return ``P_F``.
    """
    return cell_probability(target_probability(auv_target_dist, sonar_radius, p_detect, model), target_cells,
                            n_cells, p_false)


def target_probability(auv_target_dist: np.ndarray, sonar_radius: float, p_detect: float, model: str) -> np.ndarray:
    """``P_D(d)`` of each AUV for each target's cell, ``(A, T)`` (read-only for ``"constant"``)."""
    if model == "exponential":
        return np.exp(auv_target_dist * (-1.0 / sonar_radius))  # falls with distance
    return _filled(*auv_target_dist.shape, p_detect)


def cell_probability(p_target: np.ndarray, target_cells: np.ndarray, n_cells: int, p_false: float) -> np.ndarray:
    """``P(D=1)`` for every AUV and cell from each target's ``P_D(d)`` (:func:`detection_probability`)."""
    p = _filled(len(p_target), n_cells, p_false).copy()
    if len(set(target_cells.tolist())) == len(target_cells):
        p[:, target_cells] = p_target  # the common case: at most one target per cell
    else:
        # several targets share a cell: the nearest one (largest P_D(d)) counts
        p[:, target_cells] = -np.inf
        np.maximum.at(p, (slice(None), target_cells), p_target)
    return p


def sonar_returns(rng: np.random.Generator, p_one: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """Draw ``D`` for every cell; cells outside the footprint return no measurement (False).

    Every cell is drawn each step, so the random stream does not depend on where AUVs are.
    """
    return (rng.random(p_one.shape) < p_one) & footprint
