"""Wall half-links: the prescribed-displacement boundary faces of a problem."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(eq=False)
class Walls:
    """Wall half-links (docs/formulation.md, "Boundary conditions").

    ``full`` faces have a prescribed displacement ``g`` (W, 2) at their centroid; ``roller``
    faces a prescribed normal displacement ``value`` (R,) along the outward normal.
    ``grad`` (W, 2, 2), the gradient of the prescribed field at the ``full`` faces (None:
    uniform g), gives the consistent law's wall target (laws/consistent.py (C10)).
    ``sigma_n`` (F,) is the applied normal traction t.n (Pa, tension positive) of every free
    face that is not a wall: the free-surface condition of the volumetric strain becomes
    sigma_nn = sigma_n instead of 0 (see :func:`dem_static.model.traction_strain_shift`).
    """

    full: np.ndarray
    g: np.ndarray
    roller: np.ndarray
    value: np.ndarray
    sigma_n: np.ndarray | None = None
    sigma_t: np.ndarray | None = None   # t.(k x n): the consistent law's traction condition
    grad: np.ndarray | None = None      # (W, 2, 2) d g_a / d x_b of the prescribed field at
                                        # the ``full`` faces (the consistent law's (C10))

    @classmethod
    def none(cls) -> "Walls":
        return cls(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0))

    @property
    def faces(self) -> np.ndarray:
        """Every wall face (a contact for V^c and e_i)."""
        return np.concatenate([self.full, self.roller])

    def contact_mask(self, n_faces) -> np.ndarray:
        mask = np.zeros(n_faces, bool)
        mask[self.faces] = True
        return mask
