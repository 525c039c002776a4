"""Standard blocks: a square-lattice tessellation in closed form, meshed blocks, the block
problem of the benchmarks, and the affine fields and particle sets of the patch tests.

The general scenes come from :mod:`meshing`; :func:`square_lattice` needs no geometry.
"""

from __future__ import annotations

import numpy as np

from meshing.tessellation import Tessellation


def square_lattice(nx, ny, h, x0=0.0, y0=0.0, region="block",
                   tags=("bottom", "right", "top", "left")) -> Tessellation:
    """nx x ny square cells of side h, lower-left corner (x0, y0), one region.

    Examples
    --------
    >>> t = square_lattice(3, 2, 0.5)
    >>> t.n_cells, t.n_links, t.n_faces
    (6, 7, 10)
    """
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny))
    ix, iy = ix.ravel(), iy.ravel()
    idx = ix + nx * iy
    seeds = np.stack([x0 + (ix + 0.5) * h, y0 + (iy + 0.5) * h], axis=1)
    corner = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * h
    verts = (seeds[:, None, :] + corner[None]).reshape(-1, 2)
    area = np.full(nx * ny, h * h)
    # links: right neighbour and upper neighbour
    right = ix < nx - 1
    up = iy < ny - 1
    link_cells = np.concatenate([np.stack([idx[right], idx[right] + 1], 1),
                                 np.stack([idx[up], idx[up] + nx], 1)])
    mid = 0.5 * (seeds[link_cells[:, 0]] + seeds[link_cells[:, 1]])
    half = np.where(np.arange(len(link_cells))[:, None] < right.sum(), [0.0, 0.5 * h], [0.5 * h, 0.0])
    link_ends = np.stack([mid - half, mid + half], axis=1)
    # free faces: (cell mask, outward normal) per side, in the order of ``tags``
    sides = [(iy == 0, (0.0, -1.0)), (ix == nx - 1, (1.0, 0.0)),
             (iy == ny - 1, (0.0, 1.0)), (ix == 0, (-1.0, 0.0))]
    cells, normals, tag_ids = [], [], []
    for k, (mask, normal) in enumerate(sides):          # four sides, not a loop over cells
        cells.append(idx[mask])
        normals.append(np.tile(normal, (mask.sum(), 1)))
        tag_ids.append(np.full(mask.sum(), k))
    face_cell = np.concatenate(cells)
    face_normal = np.concatenate(normals)
    face_centroid = seeds[face_cell] + 0.5 * h * face_normal
    tangent = np.stack([-face_normal[:, 1], face_normal[:, 0]], 1) * 0.5 * h
    return Tessellation(
        seeds=seeds, region=np.zeros(nx * ny, np.int64),
        cell_offsets=np.arange(0, 4 * nx * ny + 1, 4), cell_vertices=verts, area=area,
        cell_r_area=area * seeds[:, 0], link_cells=link_cells,
        link_length=np.full(len(link_cells), h), link_centroid=mid, link_ends=link_ends,
        link_tag=np.full(len(link_cells), -1), face_cell=face_cell,
        face_tag=np.concatenate(tag_ids), face_length=np.full(len(face_cell), h),
        face_centroid=face_centroid, face_normal=face_normal,
        face_ends=np.stack([face_centroid - tangent, face_centroid + tangent], 1),
        face_distance=np.full(len(face_cell), 0.5 * h), region_names=(region,), tags=tuple(tags))


def block(kind="square", h=0.1, x0=0.0, y0=0.0, width=1.0, height=1.0, lloyd=5, seed=0):
    """The tessellation of a rectangle by :func:`meshing.tessellate` ("square", "hex" or
    "random" = Lloyd-relaxed random seeds), tags bottom, right, top, left, region "block"."""
    from meshing import Lattice, RandomSeeding, Region, Scene, rectangle, tessellate

    seeding = (RandomSeeding(h=h, lloyd=lloyd, seed=seed) if kind == "random"
               else Lattice(kind, h=h))
    shape = rectangle(x0, y0, x0 + width, y0 + height, tags=("bottom", "right", "top", "left"))
    return tessellate(Scene([Region("block", shape, seeding=seeding)]))


def block_problem(tess, nu=0.3, E=1.0e9, mode="plane_strain", traction=(1.0e5, -2.0e5),
                  roller=False):
    """The benchmarks' block: ``tess`` (or a :func:`block` kind name) on a bottom wall, the
    top sheared and pressed by ``traction`` (Pa), optionally a roller on the left side."""
    from ..materials import Material
    from ..model import build_model
    from ..problem import Problem

    if isinstance(tess, str):
        tess = block(tess)
    p = Problem(build_model(tess, Material(E, nu), mode))
    p.prescribe("bottom", (0.0, 0.0))
    if roller:
        p.roller("left", 0.0)
    p.traction("top", traction)
    return p


def affine_field(model, G):
    """u_i = G x_i and theta_i = the skew part of G (a uniform strain plus a rotation)."""
    G = np.asarray(G, float)
    return model.x @ G.T, 0.5 * (G[1, 0] - G[0, 1])


def affine_stress(model, G):
    """(sigma (2, 2), trace) of the affine field u = G x in a one-material 2D model; in
    axisymmetric mode the trace counts the hoop strain u_r / r = G[0, 0]."""
    G = np.asarray(G, float)
    E = 0.5 * (G + G.T)
    tr = np.trace(E) + (G[0, 0] if model.axisymmetric else 0.0)
    return 2.0 * model.mu[0] * E + model.lam[0] * tr * np.eye(2), tr


def traction_patch(model, G, tags):
    """The affine patch test under tractions: sigma n of :func:`affine_stress` on the free
    faces of ``tags``, the rigid modes held at the particle nearest the seeds' centroid by the
    affine field's values (u_y alone in axisymmetric mode). Returns (problem, sigma, U,
    theta)."""
    from ..problem import Problem
    U, theta = affine_field(model, G)
    sigma, _ = affine_stress(model, G)
    p = Problem(model)
    for tag in tags:
        p.traction(tag, model.face_n[p.faces(tag)] @ sigma.T)
    a = int(np.argmin(np.hypot(*(model.x - model.x.mean(0)).T)))
    p.fix(a, "uy", U[a, 1])
    if not model.axisymmetric:
        p.fix(a, "ux", U[a, 0])
        p.fix(a, "theta", theta)
    return p, sigma, U, theta


def interface_shear_field(materials, tau=1e6, y0=0.5):
    """u(x) (n, 3) of the piecewise-affine simple shear sigma_xy = ``tau`` of two materials
    ((E, nu) below and above the plane y = ``y0``), continuous across it: the exact state of
    the 3D interface patch."""
    Gs = []
    for E, nu in materials:
        G = np.zeros((3, 3))
        G[0, 1] = tau * 2 * (1 + nu) / E                      # sigma_xy / mu
        Gs.append(G)
    shift = (Gs[0] - Gs[1]) @ [0.0, y0, 0.0]

    def field(x):
        return np.where((x[:, 1] > y0)[:, None], x @ Gs[1].T + shift, x @ Gs[0].T)
    return field


def irregular_particles(model, tol=1e-10) -> np.ndarray:
    """Particles with a free face or with a face whose centroid is off the line of centres
    (by more than tol * D): where the volumetric sum of eq. 13 is not exact for an affine
    field (docs/formulation.md, patch tests)."""
    t = np.stack([-model.n[:, 1], model.n[:, 0]], axis=1)
    mid = 0.5 * (model.x[model.link_i] + model.x[model.link_j])
    off = np.abs(np.sum((model.c - mid) * t, axis=1)) > tol * model.D
    return np.unique(np.concatenate([model.face_cell, model.link_i[off], model.link_j[off]]))


def neighbours(model, particles) -> np.ndarray:
    """``particles`` and every particle linked to one of them."""
    hit = np.isin(model.link_i, particles) | np.isin(model.link_j, particles)
    return np.unique(np.concatenate([particles, model.link_i[hit], model.link_j[hit]]))
