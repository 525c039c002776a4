"""Boundary conditions and loads on a 3D model (docs/formulation-3d.md, "Conditions").

Forces in N, displacements in m, tractions and pressures in Pa, body forces in N/m^3.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .assembly import assemble_stiffness
from dem_static.laws.solid import Walls3D
from .model import DOF_NAMES, NDOF, Model3D

DOFS = {name: k for k, name in enumerate(DOF_NAMES)}


@dataclass(eq=False)
class Assembled3D:
    K: sp.csr_matrix
    f: np.ndarray
    f_walls: np.ndarray
    fixed_dofs: np.ndarray
    fixed_values: np.ndarray
    time: float

    def free_system(self):
        """(K, b, free, x0) with b = f - K x0: K_ff u_f = b_f."""
        n = self.K.shape[0]
        free = np.ones(n, bool)
        free[self.fixed_dofs] = False
        x0 = np.zeros(n)
        x0[self.fixed_dofs] = self.fixed_values
        return self.K, self.f - self.K @ x0, free, x0


class Problem3D:
    """A 3D model with walls, rollers / symmetry planes, point constraints and loads.

    >>> from meshing.solid import box, Cubic
    >>> from dem_static.materials import Material
    >>> from dem_static.solid import build_model3d, solve3d
    >>> p = Problem3D(build_model3d(box((0, 0, 0), (1, 1, 1), Cubic(0.25)), Material(1.0, 0.3)))
    >>> p.prescribe("zmin", (0, 0, 0)); p.traction("zmax", (0, 0, 1e-3))
    >>> bool(solve3d(p).u[:, 2].max() > 0)
    True
    """

    def __init__(self, model: Model3D, tessellation=None):
        self.model = model
        self.tessellation = tessellation
        F, N = model.n_faces, model.n_particles
        self._kind = np.zeros(F, np.int8)        # 0 free, 1 prescribed, 2 roller
        self._g = np.zeros((F, 3))
        self._value = np.zeros(F)
        self._fixed = np.zeros(NDOF * N, bool)
        self._fixed_value = np.zeros(NDOF * N)
        self._loads = np.zeros((N, NDOF))
        self._face_force = np.zeros((F, 3))

    # ------------------------------------------------------------ conditions
    def prescribe(self, tag, u):
        """Prescribed displacement (3-vector or callable c (F,3) -> (F,3)) on ``tag``."""
        f = self.faces(tag)
        self._kind[f] = 1
        self._g[f] = _vector(u, self.model.face_c[f], "u")

    def roller(self, tag, value=0.0):
        """Prescribed normal displacement (along the outward normal) on ``tag``."""
        f = self.faces(tag)
        self._kind[f] = 2
        self._value[f] = _scalar(value, self.model.face_c[f], "value")

    def symmetry(self, tag):
        """A symmetry plane: zero normal displacement, free tangential motion."""
        self.roller(tag, 0.0)

    def fix(self, particles, dof, value=0.0):
        """Point constraint on DOF ``dof`` (ux uy uz tx ty tz) of ``particles``."""
        if dof not in DOFS:
            raise ValueError(f"unknown dof {dof!r}; choose one of {list(DOFS)}")
        p = self._particles(particles)
        idx = NDOF * p + DOFS[dof]
        self._fixed[idx] = True
        self._fixed_value[idx] = np.broadcast_to(np.asarray(value, float), p.shape)

    def fix_field(self, particles, u, theta=None):
        """Point constraints of all six DOFs: u (n, 3) and theta (n, 3) (default 0)."""
        p = self._particles(particles)
        vals = np.zeros((len(p), 6))
        vals[:, :3] = u
        if theta is not None:
            vals[:, 3:] = theta
        idx = (NDOF * p[:, None] + np.arange(6)).ravel()
        self._fixed[idx] = True
        self._fixed_value[idx] = vals.ravel()

    # ------------------------------------------------------------ loads
    def traction(self, tag, t):
        """Traction (Pa) on ``tag``: force t S at the face centroid (force and torque)."""
        f = self.faces(tag)
        m = self.model
        force = _vector(t, m.face_c[f], "t") * m.face_S[f, None]
        self._face_force[f] += force
        self._add_at(m.face_cell[f], m.face_c[f], force)

    def pressure(self, tag, p):
        """Pressure p (Pa): traction -p n."""
        f = self.faces(tag)
        pn = _scalar(p, self.model.face_c[f], "p")
        nrm = self.model.face_n[f]
        self.traction(tag, lambda x: -pn[:, None] * nrm)

    def body_force(self, region, b, moment=False):
        """Body force (N/m^3, 3-vector or callable x (n,3) -> (n,3)): F_i = b V_i at the seed;
        ``moment``: also its moment (g_i - x_i) x F_i about the seed (g_i the cell centroid;
        the work-equivalent load of a uniform b for the cell's rigid motion)."""
        names = self.model.region_names
        if region not in names:
            raise KeyError(f"unknown region {region!r}; the model has {list(names)}")
        cells = np.flatnonzero(self.model.region == names.index(region))
        F = _vector(b, self.model.x[cells], "b") * self.model.V[cells, None]
        np.add.at(self._loads, (cells[:, None], [0, 1, 2]), F)
        if moment:
            if self.model.centroid is None:
                raise ValueError("body_force(moment=True) needs the cell centroids")
            arm = self.model.centroid[cells] - self.model.x[cells]
            np.add.at(self._loads, (cells[:, None], [3, 4, 5]), np.cross(arm, F))

    def point_force(self, particle, F, torque=(0.0, 0.0, 0.0)):
        p = self._particles(particle)
        np.add.at(self._loads, (p[:, None], [0, 1, 2]), np.broadcast_to(F, (len(p), 3)))
        np.add.at(self._loads, (p[:, None], [3, 4, 5]), np.broadcast_to(torque, (len(p), 3)))

    # ------------------------------------------------------------ queries
    def faces(self, tag):
        tags = self.model.tags
        if tag not in tags:
            raise KeyError(f"unknown tag {tag!r}; the tessellation has {list(tags)}")
        f = np.flatnonzero(self.model.face_tag == tags.index(tag))
        if f.size == 0:
            raise ValueError(f"tag {tag!r} has no free faces")
        return f

    def walls(self) -> Walls3D:
        m = self.model
        full = np.flatnonzero(self._kind == 1)
        roller = np.flatnonzero(self._kind == 2)
        fn = np.einsum("ij,ij->i", self._face_force, m.face_n)
        sigma_n = fn / m.face_S
        sigma_n[self._kind > 0] = 0.0
        force = self._face_force.copy()
        force[self._kind > 0] = 0.0
        return Walls3D(full, self._g[full], roller, self._value[roller], sigma_n, force)

    def traction_forces(self):
        return self._face_force.copy()

    @property
    def fixed_dofs(self):
        return np.flatnonzero(self._fixed)

    @property
    def fixed_values(self):
        return self._fixed_value[self._fixed]

    @property
    def loads(self):
        return self._loads.ravel().copy()

    def assemble(self) -> Assembled3D:
        t0 = time.perf_counter()
        K, fw = assemble_stiffness(self.model, self.walls())
        return Assembled3D(K, self.loads + fw, fw, self.fixed_dofs, self.fixed_values,
                           time.perf_counter() - t0)

    # ------------------------------------------------------------ helpers
    def _particles(self, particles):
        p = np.atleast_1d(np.asarray(particles, np.int64))
        if p.size and (p.min() < 0 or p.max() >= self.model.n_particles):
            raise IndexError(f"particle index out of range [0, {self.model.n_particles})")
        return p

    def _add_at(self, cells, points, force):
        arm = points - self.model.x[cells]
        np.add.at(self._loads, (cells[:, None], [0, 1, 2]), force)
        np.add.at(self._loads, (cells[:, None], [3, 4, 5]), np.cross(arm, force))


def _vector(value, points, name):
    out = np.asarray(value(points) if callable(value) else value, float)
    try:
        return np.broadcast_to(out, (len(points), 3)).copy()
    except ValueError:
        raise ValueError(f"{name} must be a 3-vector or an array ({len(points)}, 3), got "
                         f"shape {out.shape}") from None


def _scalar(value, points, name):
    out = np.asarray(value(points) if callable(value) else value, float)
    try:
        return np.broadcast_to(out, (len(points),)).copy()
    except ValueError:
        raise ValueError(f"{name} must be a scalar or an array ({len(points)},), got shape "
                         f"{out.shape}") from None
