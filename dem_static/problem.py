"""Boundary conditions and loads on a DEM model, 2D or 3D, and their assembly into K u = f.

docs/formulation.md, "Boundary conditions" (docs/formulation-3d.md, "Conditions", in 3D). Forces
in N (per radian in axisymmetric mode), displacements in m, tractions and pressures in Pa,
body forces in N/m^3. One :class:`Problem` for both: the model's dimension (``model.dim``,
2 or 3) sets the DOFs per particle (3: u_x, u_y, theta; 6: u_x, u_y, u_z, t_x, t_y, t_z),
the width of the vectors (2 or 3 components) and the laws assembled.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from meshing.ragged import cross

from .errors import ConflictError
from .laws.solid import Walls3D
from .walls import Walls


def dofs_of(model) -> dict:
    """{DOF name: index within a particle} of the model's dimension."""
    return {name: k for k, name in enumerate(model.dof_names)}


@dataclass(eq=False)
class Assembled:
    """K (n x n CSR, n = 3N or 6N), total load f = f_loads + f_walls, and the point
    constraints."""

    K: sp.csr_matrix
    f: np.ndarray
    f_loads: np.ndarray
    f_walls: np.ndarray
    fixed_dofs: np.ndarray
    fixed_values: np.ndarray
    time: float

    def free_system(self):
        """(K, b, free, x0): b = f - K x0 with x0 the prescribed DOF values (zero elsewhere)
        and ``free`` the mask of unknown DOFs, so that K_ff u_f = b_f."""
        n = self.K.shape[0]
        free = np.ones(n, bool)
        free[self.fixed_dofs] = False
        x0 = np.zeros(n)
        x0[self.fixed_dofs] = self.fixed_values
        return self.K, self.f - self.K @ x0, free, x0


class Problem:
    """A model (2D :class:`~dem_static.model.Model` or 3D
    :class:`~dem_static.solid.Model3D`) with its walls, point constraints and loads.

    Vectors have the model's dimension (2 or 3 components); DOF names are ``ux uy theta``
    in 2D and ``ux uy uz tx ty tz`` in 3D (the model's ``dof_names``).

    Examples
    --------
    >>> from dem_static import Material, build_model, Problem, solve
    >>> from dem_static.gallery.lattices import square_lattice
    >>> p = Problem(build_model(square_lattice(4, 4, 0.25), Material(1.0, 0.25)))
    >>> p.prescribe("bottom", (0.0, 0.0)); p.traction("top", (0.0, 1e-3))
    >>> bool(solve(p).u[:, 1].max() > 0)
    True

    The same in 3D:

    >>> from meshing.solid import box, Cubic
    >>> from dem_static.solid import build_model3d
    >>> p = Problem(build_model3d(box((0, 0, 0), (1, 1, 1), Cubic(0.25)), Material(1.0, 0.3)))
    >>> p.prescribe("zmin", (0, 0, 0)); p.traction("zmax", (0, 0, 1e-3))
    >>> bool(solve(p).u[:, 2].max() > 0)
    True
    """

    def __init__(self, model):
        self.model = model
        self.dim = int(model.dim)
        self.dofs = dofs_of(model)
        self.ndof = len(self.dofs)
        F, N, n = model.n_faces, model.n_particles, len(self.dofs) * model.n_particles
        self._wall_kind = np.zeros(F, np.int8)        # 0 free, 1 prescribed, 2 roller
        self._wall_g = np.zeros((F, self.dim))
        self._wall_value = np.zeros(F)
        self._wall_grad = np.zeros((F, self.dim, self.dim))   # d g_a / d x_b of the walls
        self._fixed = np.zeros(n, bool)
        self._fixed_value = np.zeros(n)
        self._fix_source = np.full(n, -1)              # index into _sources (scene labels)
        self._sources: list[str] = []
        self._loads = np.zeros((N, self.ndof))
        self._body = np.zeros(self.dim)                # resultant of the body forces
        self._face_force = np.zeros((F, self.dim))     # applied traction forces t S_f
        self.symmetry_tags: list[str] = []             # tags given by symmetry()

    # ------------------------------------------------------------ boundary conditions
    def prescribe(self, tag, u, gradient=None):
        """Prescribed displacement ``u`` (a vector or callable x(F,d) -> (F,d)) on the faces
        tagged ``tag``: wall half-links of stiffness K_s S/h (docs/formulation.md, walls).

        ``gradient`` (a d x d matrix d u_a / d x_b, or (F, d, d) per face) is the gradient of
        the prescribed field at the faces, which the consistent law's wall target uses
        (laws/consistent.py (C10)); by default zero for a vector ``u`` and, for a callable,
        its central differences over the seed-face distance h_f (exact for a quadratic
        field)."""
        faces = self.faces(tag)
        self._no_load(tag, faces, "a prescribed wall")
        points = self.model.face_c[faces]
        self._wall_kind[faces] = 1
        self._wall_g[faces] = _vector_field(u, points, "u", self.dim)
        d = self.dim
        if gradient is not None:
            grad = np.asarray(gradient, float)
            try:
                grad = np.broadcast_to(grad, (len(faces), d, d))
            except ValueError:
                raise ValueError(f"gradient must be a {d} x {d} matrix or give an array of "
                                 f"shape ({len(faces)}, {d}, {d}), got shape {grad.shape}"
                                 ) from None
        elif callable(u):
            step = self.model.face_h[faces]
            grad = np.zeros((len(faces), d, d))
            for k in range(d):                  # the d directions, vectorised over the faces
                dx = np.zeros((len(faces), d))
                dx[:, k] = step
                diff = (_vector_field(u, points + dx, "u", d)
                        - _vector_field(u, points - dx, "u", d))
                grad[:, :, k] = diff / (2.0 * step[:, None])
            if not np.all(np.isfinite(grad)):
                raise ValueError(f"tag {tag!r}: u is not finite within h of its faces; give "
                                 "its gradient (prescribe(..., gradient=...))")
        else:
            grad = np.zeros((len(faces), d, d))
        self._wall_grad[faces] = grad

    def roller(self, tag, value=0.0):
        """Prescribed normal displacement ``value`` (along the outward normal) on ``tag``;
        the tangential motion is free. Still a contact for e_i."""
        faces = self.faces(tag)
        self._no_load(tag, faces, "a roller")
        self._wall_kind[faces] = 2
        self._wall_value[faces] = _scalar_field(value, self.model.face_c[faces], "value")

    def symmetry(self, tag):
        """A symmetry plane on ``tag``: zero normal displacement, free tangential motion (a
        roller with value 0). The near-mechanism check then looks for rigid motions of the
        whole body, mirrored beyond the plane (:func:`dem_static.constraints.symmetry_rows`)."""
        self.roller(tag, 0.0)
        if tag not in self.symmetry_tags:
            self.symmetry_tags.append(tag)

    def fix(self, particles, dof, value=0.0, source=None):
        """Point constraint: DOF ``dof`` of ``particles`` = ``value`` ("ux", "uy" or "theta"
        in 2D; "ux", "uy", "uz", "tx", "ty" or "tz" in 3D).

        ``source`` (e.g. ``"constraints[2]"``) names the condition: a DOF held by an earlier
        fix of another source, or (u_x, u_y) of a particle whose faces have a prescribed wall,
        is then refused (:class:`~dem_static.errors.ConflictError`, naming both) when the
        values differ, and as redundant when they agree. Without ``source`` a later fix
        overrides an earlier one (the values differing or not)."""
        if dof not in self.dofs:
            raise ValueError(f"unknown dof {dof!r}; choose one of {list(self.dofs)}")
        p = self._particles(particles)
        index = self.ndof * p + self.dofs[dof]
        values = np.broadcast_to(np.asarray(value, float), p.shape)
        if source is not None:
            self._check_fix(p, dof, index, values, source)
            self._fix_source[index] = len(self._sources)
            self._sources.append(source)
        self._fixed[index] = True
        self._fixed_value[index] = values

    def fix_field(self, particles, u, theta=None):
        """Point constraints of every DOF of ``particles``: u (n, d) and theta (n,) in 2D or
        (n, 3) in 3D (default 0)."""
        p = self._particles(particles)
        vals = np.zeros((len(p), self.ndof))
        vals[:, :self.dim] = u
        if theta is not None:
            vals[:, self.dim:] = np.reshape(theta, (len(p), self.ndof - self.dim))
        idx = (self.ndof * p[:, None] + np.arange(self.ndof)).ravel()
        self._fixed[idx] = True
        self._fixed_value[idx] = vals.ravel()

    def _check_fix(self, p, dof, index, values, source):
        def same(a, b):
            return np.isclose(a, b, rtol=1e-9, atol=1e-12 * max(np.abs(a).max(initial=0),
                                                                np.abs(b).max(initial=0)))
        held = self._fixed[index] & (self._fix_source[index] >= 0)
        if held.any():
            k = int(np.flatnonzero(held)[0])
            old = self._sources[self._fix_source[index[k]]]
            what = "is redundant with" if same(values[held], self._fixed_value[index][held]).all() \
                else "conflicts with"
            raise ConflictError(f"{source}: {dof} = {values[k]:g} of particle {int(p[k])} "
                                f"{what} {old} ({dof} = {self._fixed_value[index[k]]:g}); "
                                f"remove one of them")
        if self.dofs[dof] >= self.dim:          # a rotation: walls do not hold it
            return
        m = self.model
        walled = (self._wall_kind == 1) & np.isin(m.face_cell, p)
        if walled.any():
            f = np.flatnonzero(walled)
            pos = np.searchsorted(np.sort(p), m.face_cell[f])
            v = np.sort(p)  # values in the order of the sorted particles
            order = np.argsort(p)
            given = values[order][pos]
            wall = self._wall_g[f, self.dofs[dof]]
            if not same(wall, wall[0]).all():
                return          # a graded wall (u0 + G x): its face values are not the seeds'
            ok = same(given, wall)
            tag = m.tags[int(m.face_tag[f[0]])]
            k = int(np.flatnonzero(~ok)[0]) if not ok.all() else 0
            what = "is redundant with" if ok.all() else "conflicts with"
            raise ConflictError(f"{source}: {dof} = {given[k]:g} of particle "
                                f"{int(v[pos[k]])} {what} the prescribed wall on {tag!r} "
                                f"({dof} = {wall[k]:g} on its face); remove one of them")

    # ------------------------------------------------------------------------ loads
    def traction(self, tag, t):
        """Traction ``t`` (Pa; a vector or callable x(F,d) -> (F,d)) on the faces ``tag``:
        force t S_f at the face centroid, i.e. a force and a torque on the owner."""
        faces = self.faces(tag)
        walled = self._wall_kind[faces] > 0
        if walled.any():
            kind = "a prescribed wall" if (self._wall_kind[faces] == 1).any() else "a roller"
            raise ConflictError(f"tag {tag!r}: a traction on faces that have {kind}: the wall "
                                f"would take the load itself; remove one of them")
        m = self.model
        force = _vector_field(t, m.face_c[faces], "t", self.dim) * m.face_S[faces, None]
        self._face_force[faces] += force
        self._add_at_points(m.face_cell[faces], m.face_c[faces], force)
        if m.volumetric == "consistent" and m.axisymmetric:   # laws/consistent.py (C8)
            from .laws.consistent import traction_torque
            np.add.at(self._loads[:, 2], m.face_cell[faces], traction_torque(m, faces, force))

    def pressure(self, tag, p):
        """Pressure ``p`` (Pa; scalar or callable x(F,d) -> (F,)): traction t = -p n."""
        faces = self.faces(tag)
        pn = _scalar_field(p, self.model.face_c[faces], "p")
        normal = self.model.face_n[faces]
        self.traction(tag, lambda x: -pn[:, None] * normal)

    def body_force(self, region, b, moment=True):
        """Body force ``b`` (N/m^3; a vector or callable x(n,d) -> (n,d) at the w-weighted
        cell centroids, so that b V_i is the exact cell integral of a linear field) in the
        cells of ``region``: F_i = b * integral of w over the cell at the seed (in 3D: b V_i),
        and with ``moment`` (default) its moment about the seed, (c_i - x_i) x F_i with c_i
        the w-weighted centroid of the cell: the work-equivalent load of the particle's rigid
        motion. Without it the weight of a cell whose seed is off its centroid acts at the
        wrong point (a spurious distributed moment; measured on the graded Girkmann shell)."""
        m = self.model
        cells = np.flatnonzero(m.region == self._region_id(region))
        F = _vector_field(b, m.weight_centroid[cells], "b", self.dim) * m.weight_area[cells, None]
        if moment:
            self._add_at_points(cells, m.weight_centroid[cells], F)
        else:
            np.add.at(self._loads, (cells[:, None], np.arange(self.dim)), F)
        self._body += F.sum(axis=0)

    def balancing_pressure(self, tag) -> float:
        """The uniform pressure on ``tag`` whose resultant cancels the body forces applied so
        far along the edge's mean outward normal n = sum n_f S_f / |sum n_f S_f| (Pa):
        p = (F_body . n) / |sum n_f S_f|, e.g. a support reaction spread over a base."""
        faces = self.faces(tag)
        m = self.model
        area = np.einsum("ij,i->j", m.face_n[faces], m.face_S[faces])
        size = float(np.linalg.norm(area))
        if size == 0:
            raise ValueError(f"tag {tag!r}: its faces have no net normal (a closed curve?); "
                             "a balancing pressure needs an open edge")
        return float(self._body @ (area / size)) / size

    def point_force(self, particle, F, torque=None):
        """Force ``F`` (N, a vector or (n, d)) and ``torque`` (N m; a scalar in 2D, a
        3-vector in 3D; default 0) at the seeds of ``particle`` (an index or indices)."""
        p = self._particles(particle)
        d, rot = self.dim, self.ndof - self.dim
        np.add.at(self._loads, (p[:, None], np.arange(d)),
                  np.broadcast_to(np.asarray(F, float), (len(p), d)))
        if torque is not None:
            T = np.broadcast_to(np.asarray(torque, float), (len(p), rot) if rot > 1 else p.shape)
            np.add.at(self._loads, (p[:, None], d + np.arange(rot)), T.reshape(len(p), rot))

    def point_load(self, point, F, region=None) -> int:
        """Force ``F`` (N, a d-vector) acting at ``point`` (inside the body): on the particle
        whose cell holds the point, with the moment of its offset from the seed,
        (point - x_i) x F, i.e. the work-equivalent load of the particle's rigid motion (as
        for tractions and body forces). ``region`` restricts the search to one region's
        cells. The cell is the Voronoi cell of the nearest seed (of the region); in 2D a point
        on the far side of a clipped or conforming cell's edge goes to the neighbour whose
        polygon holds it. Returns the particle."""
        m = self.model
        q = np.asarray(point, float).reshape(self.dim)
        cand = (np.arange(m.n_particles) if region is None
                else np.flatnonzero(m.region == self._region_id(region)))
        d2 = np.sum((m.x[cand] - q) ** 2, axis=1)
        near = cand[np.argsort(d2, kind="stable")[:8]]    # the nearest few seeds
        k = int(near[0])
        if self.dim == 2:
            inside = _holding_cells(m, near, q)
            if inside.size:
                k = int(inside[0])
        self._add_at_points(np.array([k]), q[None, :], np.asarray(F, float).reshape(1, -1))
        return k

    # ---------------------------------------------------------------------- queries
    def faces(self, tag) -> np.ndarray:
        """Free-face indices carrying ``tag`` (a clear error for an unknown tag)."""
        tags = self.model.tags
        if tag not in tags:
            raise KeyError(f"unknown tag {tag!r}; the tessellation has {list(tags)}")
        faces = np.flatnonzero(self.model.face_tag == tags.index(tag))
        if faces.size == 0:
            raise ValueError(f"tag {tag!r} has no free faces (an interface tag?)")
        return faces

    def walls(self):
        """The wall half-links and the applied tractions of the free faces
        (:class:`~dem_static.walls.Walls`, in 3D :class:`~dem_static.laws.solid.Walls3D`)."""
        full = np.flatnonzero(self._wall_kind == 1)
        roller = np.flatnonzero(self._wall_kind == 2)
        m = self.model
        fn = np.einsum("ij,ij->i", self._face_force, m.face_n)
        sigma_n = np.divide(fn, m.face_S, out=np.zeros_like(fn), where=m.face_S > 0)  # axis: S=0
        sigma_n[self._wall_kind > 0] = 0.0
        if self.dim == 3:
            force = self._face_force.copy()
            force[self._wall_kind > 0] = 0.0
            return Walls3D(full, self._wall_g[full], roller, self._wall_value[roller], sigma_n,
                           force, self._wall_grad[full])
        ft = cross(m.face_n, self._face_force)
        sigma_t = np.divide(ft, m.face_S, out=np.zeros_like(ft), where=m.face_S > 0)
        sigma_t[self._wall_kind > 0] = 0.0
        return Walls(full, self._wall_g[full], roller, self._wall_value[roller], sigma_n,
                     sigma_t, self._wall_grad[full])

    def traction_forces(self) -> np.ndarray:
        """Applied traction force t S_f of every free face (F, d), at the face centroid."""
        return self._face_force.copy()

    @property
    def fixed_dofs(self) -> np.ndarray:
        return np.flatnonzero(self._fixed)

    def fixed_sources(self) -> dict:
        """{source name: its fixed DOFs} of the fixes made with a ``source`` (scene
        constraints, e.g. ``"constraints[2]"``), in the order they were made."""
        dofs = np.flatnonzero(self._fixed & (self._fix_source >= 0))
        src = self._fix_source[dofs]
        out: dict = {}
        for k, name in enumerate(self._sources):
            mine = dofs[src == k]
            if len(mine):
                out.setdefault(name, []).append(mine)
        return {name: np.concatenate(v) for name, v in out.items()}

    @property
    def fixed_values(self) -> np.ndarray:
        """Prescribed values of :attr:`fixed_dofs` (same order)."""
        return self._fixed_value[self._fixed]

    @property
    def loads(self) -> np.ndarray:
        """External load vector (3N or 6N,) of tractions, body and point forces."""
        return self._loads.ravel().copy()

    def assemble(self) -> Assembled:
        """K, f and the point constraints (K u = f on the free DOFs)."""
        if self.dim == 3:
            from .solid.assembly import assemble_stiffness
        else:
            from .assembly import assemble_stiffness
        start = time.perf_counter()
        K, f_walls = assemble_stiffness(self.model, self.walls())
        fixed = self.fixed_dofs
        return Assembled(K, self.loads + f_walls, self.loads, f_walls, fixed,
                         self.fixed_values, time.perf_counter() - start)

    # ---------------------------------------------------------------------- helpers
    def _particles(self, particles) -> np.ndarray:
        p = np.atleast_1d(np.asarray(particles, np.int64))
        if p.size and (p.min() < 0 or p.max() >= self.model.n_particles):
            raise IndexError(f"particle index out of range [0, {self.model.n_particles})")
        return p

    def _no_load(self, tag, faces, kind):
        if np.any(self._face_force[faces] != 0):
            raise ConflictError(f"tag {tag!r}: {kind} on faces that carry a traction: the "
                                f"wall would take the load itself; remove one of them")

    def _region_id(self, region) -> int:
        names = self.model.region_names
        if region not in names:
            raise KeyError(f"unknown region {region!r}; the tessellation has {list(names)}")
        return names.index(region)

    def _add_at_points(self, cells, points, force):
        """Forces (n, d) at ``points``: the force and its moment about the seed."""
        arm = points - self.model.x[cells]
        d = self.dim
        np.add.at(self._loads, (cells[:, None], np.arange(d)), force)
        if d == 3:
            np.add.at(self._loads, (cells[:, None], [3, 4, 5]), np.cross(arm, force))
        else:
            np.add.at(self._loads[:, 2], cells, cross(arm, force))


def _holding_cells(model, cells, q) -> np.ndarray:
    """The cells of ``cells`` (a few) whose polygon holds the point q (2D), in order: the
    winding of q around each cell's vertex ring, with a round-off margin on the edges."""
    off = model.cell_offsets
    start, stop = off[cells], off[cells + 1]
    size = stop - start
    owner = np.repeat(np.arange(len(cells)), size)
    pos = np.arange(size.sum()) - np.repeat(np.cumsum(size) - size, size)   # within the ring
    idx = start[owner] + pos
    nxt = start[owner] + (pos + 1) % size[owner]
    p, r = model.cell_vertices[idx] - q, model.cell_vertices[nxt] - q
    side = p[:, 0] * r[:, 1] - p[:, 1] * r[:, 0]          # > 0: q left of a CCW edge
    edge = np.hypot(*(r - p).T)
    tol = 1e-12 * edge * np.sqrt(model.A[cells[owner]])
    bad = np.bincount(owner, side < -tol, len(cells)) > 0
    return cells[~bad]


def _vector_field(value, points, name, dim=2) -> np.ndarray:
    out = np.asarray(value(points) if callable(value) else value, float)
    try:
        return np.broadcast_to(out, (len(points), dim)).copy()
    except ValueError:
        raise ValueError(f"{name} must be a {dim}-vector or give an array of shape "
                         f"({len(points)}, {dim}), got shape {out.shape}") from None


def _scalar_field(value, points, name) -> np.ndarray:
    out = np.asarray(value(points) if callable(value) else value, float)
    try:
        return np.broadcast_to(out, (len(points),)).copy()
    except ValueError:
        raise ValueError(f"{name} must be a scalar or give an array of shape "
                         f"({len(points)},), got shape {out.shape}") from None
