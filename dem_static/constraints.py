"""Detection of the rigid-body modes that the boundary conditions leave free, and of
near-mechanisms, for 2D and 3D models.

The links give exactly zero energy to a rigid motion (docs/formulation.md, patch tests), so a
component is free in a rigid mode iff the walls and point constraints give it none. The
energy of each component's rigid modes is the small block Rᵀ (K_walls + P) R (P a penalty
on the fixed DOFs), vectorised over the connected components. The 3D modes (three
translations, three rotations) are built in :mod:`dem_static.solid.constraints`; the
near-mechanism test below is one for both.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import rigid
from .errors import MechanismError, UnconstrainedModelError
from .laws import wall_term
from .rigid import rigid_part

_REL_TOL = 1e-12    # eigenvalue / largest eigenvalue of the block: round-off of an exact zero
_ABS_TOL = 1e-14    # eigenvalue / penalty: a component without any constraint


def free_rigid_modes(problem) -> list[str]:
    """Descriptions of the free rigid modes, e.g. ``["translation along y", "rotation about
    (0.5, 0.5)"]``; empty when the problem is constrained. 3D: "translation along (1, 0, 0)",
    "rotation about the axis (0, 0, 1) through (x, y, z)"."""
    m = problem.model
    if m.dim == 3:
        from .solid.constraints import free_rigid_modes_3d
        return free_rigid_modes_3d(problem)
    N = m.n_particles
    n_comp, comp, count, centre = rigid.components(m)
    h = m.cell_size
    arm = m.x - centre[comp]
    p = np.arange(N)
    if m.axisymmetric:                  # the translation along z is the only rigid mode
        rows, cols, vals, n_modes = 3 * p + 1, comp, np.ones(N), 1
        gram = count[:, None]
    else:
        rows = np.concatenate([3 * p, 3 * p + 1, 3 * p, 3 * p + 1, 3 * p + 2])
        cols = np.concatenate([3 * comp, 3 * comp + 1, 3 * comp + 2, 3 * comp + 2, 3 * comp + 2])
        vals = np.concatenate([np.ones(N), np.ones(N), -arm[:, 1], arm[:, 0], np.ones(N)])
        n_modes = 3
        # Gram matrix with theta measured as a length h_i theta: diagonal (centred arms)
        gram = np.stack([count, count, np.bincount(comp, np.sum(arm**2, 1) + h**2, n_comp)], 1)
    R = sp.csr_matrix((vals, (rows, cols)), shape=(3 * N, n_modes * n_comp))
    walls = wall_term(m, problem.walls())
    B, w = walls.B, walls.w
    BR = B.tocsr() @ R
    penalty_u = float(np.mean(m.k_spring)) if m.n_links else float(np.mean(m.K_s))
    pen = np.tile([penalty_u, penalty_u, 0.0], N)
    pen[2::3] = penalty_u * h**2
    fixed = problem.fixed_dofs
    P = sp.csr_matrix((pen[fixed], (fixed, fixed)), shape=(3 * N, 3 * N))
    M = (BR.T @ sp.diags(w) @ BR + R.T @ P @ R).tocoo()
    blocks = np.zeros((n_comp, n_modes, n_modes))
    np.add.at(blocks, (M.row // n_modes, M.row % n_modes, M.col % n_modes), M.data)
    scale = np.sqrt(gram)
    blocks /= scale[:, :, None] * scale[:, None, :]
    eigval, eigvec = np.linalg.eigh(blocks)
    top = eigval[:, -1:]
    free = (eigval <= _REL_TOL * top) | (eigval <= _ABS_TOL * penalty_u)
    out = []
    for c in np.flatnonzero(free.any(axis=1)):       # only components with free modes
        coeff = eigvec[c][:, free[c]] / scale[c][:, None]
        out.extend(_describe(coeff, centre[c], m.axisymmetric, np.sqrt(gram[c, -1] / count[c])))
    return out


def check_constrained(problem) -> None:
    """Raise :class:`UnconstrainedModelError` naming the free rigid modes, if any."""
    modes = free_rigid_modes(problem)
    if modes:
        raise UnconstrainedModelError(
            "the boundary conditions leave free rigid modes: " + "; ".join(modes)
            + " (add walls, rollers" + (", symmetry planes" if problem.model.dim == 3 else "")
            + " or point constraints with Problem.fix)")


def _describe(coeff, centre, axisymmetric, length) -> list[str]:
    """Names of the modes spanned by the columns of ``coeff`` (coefficients of Tx, Ty, R)."""
    if axisymmetric:
        return ["translation along z"]
    k = coeff.shape[1]
    rotating = np.abs(coeff[2]) * length > 1e-8 * np.hypot(coeff[0], coeff[1])
    if k == 3:
        return ["translation along x", "translation along y",
                f"rotation about ({centre[0]:.6g}, {centre[1]:.6g})"]
    if not rotating.any():
        return [_translation(v) for v in coeff[:2].T]
    if k == 1:
        return [_rotation(coeff[:, 0], centre)]
    v = coeff[:, np.argmax(np.abs(coeff[2]))]
    shift = coeff[:2] @ np.array([coeff[2, 1], -coeff[2, 0]])     # the c = 0 combination
    return [_translation(shift), _rotation(v, centre)]


def _translation(d) -> str:
    d = d / np.hypot(*d)
    if abs(d[1]) < 1e-8:
        return "translation along x"
    if abs(d[0]) < 1e-8:
        return "translation along y"
    return f"translation along ({d[0]:.6g}, {d[1]:.6g})"


def _rotation(v, centre) -> str:
    # a Tx + b Ty + c k x (x - centre) = c k x (x - p) with p = centre + (-b, a)/c
    p = centre + np.array([-v[1], v[0]]) / v[2]
    return f"rotation about ({p[0]:.6g}, {p[1]:.6g})"


# ------------------------------------------------------------------ near-mechanisms
MECHANISM_SHARE = 0.995   # the rigid part carries at least this share of |x|^2
MECHANISM_DRIVE = 0.5     # ... and the loads drive it at least this much (see below)


def near_mechanism(problem, K, x, f_loads) -> str | None:
    """Describe the near-mechanism of a solved problem, or None.

    A near-mechanism is a rigid motion that the boundary conditions hold only weakly (e.g.
    the rotation of a disc held by rollers all round: its chords hold it, barely) while the
    loads drive it: the answer is then mostly that rigid motion, its size set by the weak
    restraint. Let r be the rigid part of the solution x (:func:`~.rigid.rigid_part`) and E(r) =
    rᵀ K r + the penalty on its point-constrained DOFs its energy (links give a rigid
    motion none: only walls and point constraints hold it). The test is

    - share = |r|² / |x|² >= :data:`MECHANISM_SHARE` (the answer is rigid but for a few %:
      bending of a cantilever is at most 0.992 rigid, a near-mechanism 0.9997 and more), and
    - drive = (f_loads · r) / E(r) >= :data:`MECHANISM_DRIVE`, the ratio of the rigid
      amplitude that the loads would give the rigid motion alone to the amplitude in the
      answer (about 1 for a near-mechanism; for a well-held body the rigid fit of the
      deformation meets a stiff restraint and the ratio is of order h / L or smaller; a
      balanced load, e.g. a weight and its support pressure, or walls that move the body,
      give about 0).

    Its cost is that of two sparse products (no eigenvalue solve)."""
    m = problem.model
    share, drive, coeff, comp = mechanism_measures(problem, K, x, f_loads)
    if share < MECHANISM_SHARE or drive < MECHANISM_DRIVE:
        return None
    big = int(np.argmax(np.bincount(comp, minlength=len(coeff))))
    c = coeff[big]
    centre = m.x[comp == big].mean(0)
    if m.dim == 3:
        from .solid.constraints import mode_name_3d
        arm = np.sqrt(np.mean(np.sum((m.x[comp == big] - centre) ** 2, 1)))
        mode = mode_name_3d(c[:3], c[3:], centre, arm)
    elif m.axisymmetric:
        mode = "translation along z"
    else:
        arm = np.sqrt(np.mean(np.sum((m.x[comp == big] - centre) ** 2, 1)))
        if abs(c[2]) * arm > 0.5 * np.hypot(c[0], c[1]):
            p = centre + np.array([-c[1], c[0]]) / c[2]
            p = np.where(np.abs(p) < 1e-3 * arm, 0.0, p) + 0.0     # round-off off the origin
            mode = f"rotation about ({p[0]:.4g}, {p[1]:.4g})"
        else:
            mode = _translation(c[:2])
    return (f"a near-mechanism: {100 * share:.1f} % of the displacement is a rigid {mode} "
            f"that the boundary conditions barely hold (load drive {drive:.2f} >= "
            f"{MECHANISM_DRIVE}): the answer would be that rigid motion; add a wall or point "
            f"constraint that holds it" + _symmetry_hint(problem, K, x, f_loads))


def _symmetry_hint(problem, K, x, f_loads) -> str:
    """The end of the near-mechanism message when rollers with value 0 on planes hold the
    motion and the check passes with those planes read as symmetry planes (the revolved
    wedge on rollers: its radial motion is the hoop stretch of the whole body); else ""."""
    import copy

    m = problem.model
    kind, value = getattr(problem, "_wall_kind", None), getattr(problem, "_wall_value", None)
    if kind is None or m.axisymmetric:
        return ""
    tags = []
    for k, tag in enumerate(m.tags):
        faces = np.flatnonzero(m.face_tag == k)
        if (tag in problem.symmetry_tags or faces.size == 0 or np.any(kind[faces] != 2)
                or np.any(value[faces] != 0)):
            continue
        n = m.face_n[faces]
        if np.abs(n - n[0]).max() <= 1e-6:                     # a plane
            tags.append(tag)
    if not tags:
        return ""
    def held(extra):
        mirrored = copy.copy(problem)
        mirrored.symmetry_tags = list(problem.symmetry_tags) + extra
        share, drive, _, _ = mechanism_measures(mirrored, K, x, f_loads)
        return share < MECHANISM_SHARE or drive < MECHANISM_DRIVE

    if not held(tags):
        return ""
    for tag in list(tags):                    # keep only the planes needed
        if held([t for t in tags if t != tag]):
            tags.remove(tag)
    names = ", ".join(repr(t) for t in tags)
    planes = "the planes of the rollers" if len(tags) > 1 else "the plane of the roller"
    are = "are mirror planes" if len(tags) > 1 else "is a mirror plane"
    return (f"; or, if {planes} with value 0 on {names} {are} of the body (a sector of a "
            f"body of revolution, a symmetric half), make {'them' if len(tags) > 1 else 'it'} "
            f"symmetry planes (type = \"symmetry\" in a scene, Problem.symmetry): the body "
            f"then goes on beyond them and that motion is no rigid motion of it")


def symmetry_rows(problem) -> np.ndarray | None:
    """Linear conditions C c = 0 on the rigid-mode coefficients c (2D: T_x, T_y, rotation;
    3D: t, w) that make a rigid motion symmetric about every planar symmetry plane of the
    problem (:meth:`~dem_static.Problem.symmetry`), or None without one.

    A symmetry plane is no support: it says that the body goes on, mirrored, beyond it. The
    rigid motions of that whole body are those symmetric about the plane: zero normal
    translation and, in 3D, a rotation about the plane's normal only (2D: no rotation). A
    wedge between two symmetry planes (a revolved section) keeps only the translation along
    the axis: its radial "translation" is the hoop stretching, which the planes hold as the
    axisymmetric model's hoop term does, not a rigid motion."""
    m = problem.model
    if m.axisymmetric or not getattr(problem, "symmetry_tags", None):
        return None
    rows = []
    for tag in problem.symmetry_tags:
        n = m.face_n[problem.faces(tag)]
        mean = n.mean(0)
        mean /= np.linalg.norm(mean)
        if np.abs(n - mean).max() > 1e-6:         # a curved symmetry surface: no condition
            continue
        if m.dim == 2:
            rows += [[mean[0], mean[1], 0.0], [0.0, 0.0, 1.0]]
        else:
            e = np.linalg.svd(mean[None, :])[2][1:]          # two in-plane directions
            rows += [np.r_[mean, 0.0, 0.0, 0.0], np.r_[0.0, 0.0, 0.0, e[0]],
                     np.r_[0.0, 0.0, 0.0, e[1]]]
    return np.array(rows) if rows else None


def symmetric_part(problem, coeff, comp):
    """The rigid part restricted to the motions symmetric about the problem's symmetry
    planes (:func:`symmetry_rows`): (r, coefficients), the closest such rigid motion in the
    metric of :func:`~.rigid.rigid_part`; unchanged (None for r) without symmetry planes."""
    C = symmetry_rows(problem)
    if C is None:
        return None, coeff
    m = problem.model
    _, sv, vt = np.linalg.svd(C)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    N = vt[rank:].T                                     # (k, free) basis of C c = 0
    G, arm = rigid.gram(m, comp)
    if N.shape[1] == 0:
        coeff = np.zeros_like(coeff)
    else:
        A = np.einsum("ia,cij,jb->cab", N, G, N)
        rhs = np.einsum("ia,cij,cj->ca", N, G, coeff)
        coeff = np.linalg.solve(A, rhs[:, :, None])[:, :, 0] @ N.T
    return rigid.motion(coeff[comp], arm).ravel(), coeff


def mechanism_measures(problem, K, x, f_loads):
    """(share, drive, rigid coefficients, component of each particle) of
    :func:`near_mechanism`; with symmetry planes, of the rigid part symmetric about them
    (:func:`symmetric_part`)."""
    m = problem.model
    r, coeff, comp = rigid_part(m, x)
    r_sym, coeff = symmetric_part(problem, coeff, comp)
    r = r if r_sym is None else r_sym
    nd = m.ndof                                  # DOFs per particle: d translations first
    h2 = np.repeat(m.cell_size ** 2, nd).reshape(-1, nd)
    h2[:, :m.dim] = 1.0
    h2 = h2.ravel()
    norm_r, norm_x = float(r @ (h2 * r)), float(x @ (h2 * x))
    if norm_x == 0 or norm_r == 0:
        return 0.0, 0.0, coeff, comp
    penalty_u = float(np.mean(m.k_spring)) if m.n_links else float(np.mean(m.K_s))
    pen = penalty_u * h2
    fixed = problem.fixed_dofs
    energy = float(r @ (K @ r)) + float(np.sum(pen[fixed] * r[fixed] ** 2))
    drive = float(f_loads @ r) / energy if energy > 0 else 0.0
    return norm_r / norm_x, drive, coeff, comp


def check_near_mechanism(problem, K, x, f_loads, action="refuse") -> None:
    """Raise :class:`~dem_static.errors.MechanismError` (``action="refuse"``), warn
    (``"warn"``) or do nothing (``"ignore"``) on a near-mechanism (:func:`near_mechanism`)."""
    if action == "ignore":
        return
    message = near_mechanism(problem, K, x, f_loads)
    if message is None:
        return
    if action == "warn":
        import warnings
        warnings.warn(message, RuntimeWarning, stacklevel=3)
        return
    raise MechanismError(message)
