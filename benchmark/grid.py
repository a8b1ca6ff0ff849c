"""The discretised mission area and the lookup tables that keep the env step loop-free.

Cells are numbered row-major, ``flat = iy * grid_x + ix``; a map of shape ``(C,)`` reshapes
to ``(grid_y, grid_x)`` with row 0 at the bottom (y = 0) edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.config import EnvConfig


@dataclass(frozen=True)
class Grid:
    """Cell geometry plus precomputed footprint and crop tables for one scenario."""

    grid_x: int
    grid_y: int
    cell_w: float
    cell_h: float
    centres: np.ndarray  # (C, 2) cell centres in metres
    footprints: np.ndarray  # (C, C) bool: footprints[c] is the detection area of an AUV in cell c
    crop_index: np.ndarray  # (C, L_o * L_o) indices into a map padded with one extra slot (index C)

    @property
    def n_cells(self) -> int:
        return self.grid_x * self.grid_y

    def cell_of(self, positions: np.ndarray) -> np.ndarray:
        """Flat cell index of each position inside the area, ``floor(x / cell)`` clipped to the grid.

        Only the upper edge needs clipping (``x = L`` falls in the last cell); this runs
        twice per env step, so it avoids ``np.clip``'s overhead.
        """
        ij = (positions * self._per_metre).astype(np.intp)  # (..., 2) column and row
        np.minimum(ij, self._last_cell, out=ij)
        return ij @ self._strides

    def __post_init__(self) -> None:
        # cell_of's constants, built once (the same products as one reciprocal per axis)
        object.__setattr__(self, "_per_metre", np.array([1.0 / self.cell_w, 1.0 / self.cell_h]))
        object.__setattr__(self, "_last_cell", np.array([self.grid_x - 1, self.grid_y - 1], dtype=np.intp))
        object.__setattr__(self, "_strides", np.array([1, self.grid_x], dtype=np.intp))


def detection_area(centres: np.ndarray, sonar_radius: float) -> np.ndarray:
    """Eq. 3: cells whose centre lies within ``R_s`` of the centre of the AUV's own cell."""
    d2 = ((centres[:, None, :] - centres[None, :, :]) ** 2).sum(-1)
    # a tolerance of a micrometre keeps cells exactly at R_s inside despite rounding
    return d2 <= (sonar_radius + 1e-6) ** 2


def crop_indices(grid_x: int, grid_y: int, size: int) -> np.ndarray:
    """For each cell, the flat indices of the ``size x size`` square centred on it.

    Squares reaching outside the area point at the padding slot ``C`` (section 4.3).
    Rows of the crop run along y, columns along x, like the maps.
    """
    half = size // 2
    n_cells = grid_x * grid_y
    iy, ix = np.divmod(np.arange(n_cells), grid_x)
    offs = np.arange(-half, half + 1)
    ys = iy[:, None, None] + offs[None, :, None]
    xs = ix[:, None, None] + offs[None, None, :]
    inside = (xs >= 0) & (xs < grid_x) & (ys >= 0) & (ys < grid_y)
    flat = np.where(inside, ys * grid_x + xs, n_cells)
    return flat.reshape(n_cells, size * size)


def build_grid(cfg: EnvConfig) -> Grid:
    iy, ix = np.divmod(np.arange(cfg.n_cells), cfg.grid_x)
    centres = np.stack([(ix + 0.5) * cfg.cell_width, (iy + 0.5) * cfg.cell_height], axis=1)
    return Grid(
        grid_x=cfg.grid_x,
        grid_y=cfg.grid_y,
        cell_w=cfg.cell_width,
        cell_h=cfg.cell_height,
        centres=centres,
        footprints=detection_area(centres, cfg.sonar_radius),
        crop_index=crop_indices(cfg.grid_x, cfg.grid_y, cfg.obs_size),
    )
