"""The DEM model: per-link, per-particle and per-free-face arrays derived from a tessellation.

Every quantity follows docs/formulation.md, "Particles, links, modes"; the stiffnesses come from
the laws of :mod:`dem_static.laws`. The model keeps the cell polygons (for export, loads and
post-processing), so nothing downstream needs the tessellation. Units: SI (m, Pa, N);
in axisymmetric mode surfaces and volumes are per radian.
"""

from __future__ import annotations

from dataclasses import dataclass

import warnings

import numpy as np

from meshing.ragged import rows as take_rows
from meshing.ragged import areas_and_moments
from meshing.ragged import weighted_moments

from . import laws
from .laws import DIM
from .materials import MODES, Material


@dataclass(eq=False)
class Model:
    """Arrays of a DEM model (N particles, L links, F free faces).

    Link stiffnesses between two materials use the series (Reuss) combination of the two
    half-links (:func:`dem_static.laws.series`). ``V_c, V_F, phi, g`` are those of the bare
    model (every free face free); a problem with walls recomputes them with
    :func:`dem_static.laws.volume_fractions`.
    """

    mode: str
    thickness: float
    beta: float
    tags: tuple
    region_names: tuple
    # particles
    x: np.ndarray          # (N, 2) seeds
    region: np.ndarray     # (N,)
    A: np.ndarray          # (N,) section area
    V: np.ndarray          # (N,) volume: A t (plane) or A r_i (axisymmetric)
    r: np.ndarray          # (N,) radius of the seed (x coordinate)
    weight_area: np.ndarray  # (N,) integral of w over the cell (t A or integral of r)
    E: np.ndarray
    nu: np.ndarray
    density: np.ndarray    # (N,) kg/m^3 of the particle's material
    K_s: np.ndarray        # (N,) eq. 16
    lam: np.ndarray        # (N,) eq. 17 (lambda* in plane stress)
    mu: np.ndarray         # (N,) K_s / 2
    c_free: np.ndarray     # (N,) c of g_i
    V_c_links: np.ndarray  # (N,) eq. 4 restricted to particle-particle links
    V_c: np.ndarray
    V_F: np.ndarray
    phi: np.ndarray
    g: np.ndarray
    # links
    link_i: np.ndarray     # (L,)
    link_j: np.ndarray     # (L,)
    D: np.ndarray          # (L,) eq. 2
    n: np.ndarray          # (L, 2) eq. 1, from seed i to seed j
    c: np.ndarray          # (L, 2) face centroid
    S: np.ndarray          # (L,) integral of w over the face
    I: np.ndarray          # (L,) second moment of the face about c
    k_spring: np.ndarray   # (L,) K_s S / D
    k_flex: np.ndarray     # (L,) beta E I / D
    link_tag: np.ndarray   # (L,) -1 inside a region, else the index in tags of its interface
    # free faces
    face_cell: np.ndarray  # (F,)
    face_tag: np.ndarray   # (F,)
    face_c: np.ndarray     # (F, 2) centroid
    face_n: np.ndarray     # (F, 2) outward unit normal
    face_S: np.ndarray     # (F,)
    face_h: np.ndarray     # (F,) distance seed-face line
    face_volume: np.ndarray  # (F,) (1/d) h S: free volume, or contact volume of a wall
    k_wall: np.ndarray     # (F,) K_s S / h of a wall half-link
    # cells (particle k: cell_vertices[cell_offsets[k]:cell_offsets[k+1]], CCW)
    cell_offsets: np.ndarray
    cell_vertices: np.ndarray
    weight_centroid: np.ndarray  # (N, 2) int x w dA / int w dA (w = r or t)
    # axisymmetric hoop law (see hoop_moments): eps^theta_i = (u_r,i - hoop_d_i theta_i) / r_i
    # and W_hoop = mu [m0 u_r^2 - 2 m1 u_r theta + m2 theta^2]
    hoop: str = "seed"
    hoop_d: np.ndarray | None = None
    hoop_m: np.ndarray | None = None    # (3, N): m0, m1, m2
    # volumetric law: "seed" (docs/formulation.md 3) or "consistent" (dem_static.laws.consistent)
    volumetric: str = "seed"
    cons: object = None                 # laws.consistent.ConsistentGeometry (consistent only)

    @property
    def n_particles(self) -> int:
        return int(self.x.shape[0])

    @property
    def n_links(self) -> int:
        return int(self.link_i.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.face_cell.shape[0])

    @property
    def axisymmetric(self) -> bool:
        return self.mode == "axisymmetric"

    dim = 2                 # the 3D model (dem_static.solid.Model3D) has 3
    dof_names = ("ux", "uy", "theta")   # the DOFs of a particle, in order (3D: 6)
    ndof = 3

    @property
    def stress_components(self) -> tuple:
        """The particle stress components: (sxx, syy, sxy), axisymmetric (srr, szz, srz,
        stt); with :attr:`normal_stresses` and :attr:`shear_stresses` their indices."""
        return ("srr", "szz", "srz", "stt") if self.axisymmetric else ("sxx", "syy", "sxy")

    @property
    def normal_stresses(self) -> tuple:
        return (0, 1, 3) if self.axisymmetric else (0, 1)

    shear_stresses = (2,)

    def links_with_tag(self, tag: str) -> np.ndarray:
        """Indices of the interface links carrying ``tag`` (e.g. ``"shell|ring"``)."""
        if tag not in self.tags:
            raise KeyError(f"unknown tag {tag!r}; the model has {list(self.tags)}")
        return np.flatnonzero(self.link_tag == self.tags.index(tag))

    @property
    def cell_size(self) -> np.ndarray:
        """sqrt(A_i): the local length scale (m)."""
        return np.sqrt(self.A)


VOLUMETRIC_LAWS = ("seed", "consistent")
DEFAULT_VOLUMETRIC = "consistent"


def build_model(tess, materials, mode="plane_strain", thickness=1.0, beta=1.0,
                hoop=None, volumetric=DEFAULT_VOLUMETRIC) -> Model:
    """Build the DEM model of a :class:`meshing.tessellation.Tessellation`.

    Parameters
    ----------
    tess : Tessellation
    materials : Material or dict {region name: Material}
        Every region must have one.
    mode : {"plane_strain", "plane_stress", "axisymmetric"}
    thickness : float
        Out-of-plane thickness t in plane modes (m); ignored in axisymmetric mode (w = r).
    beta : float
        Flexion coefficient of docs/formulation.md, "Flexion" (Mka3D: 1).
    hoop : {"seed", "cell"}, optional
        Axisymmetric hoop law (default: "cell" with the consistent volumetric law, which needs
        it, "seed" with the seed's). "seed": the paper's eq. 20, hoop strain u_r,i / r_i
        of the seed times the volume A_i r_i. "cell": the hoop energy of the particle's rigid
        motion integrated over its cell (see :func:`hoop_moments`); identical for u_r = a r,
        it adds the cell's own inertia that the seed value misses (an extension, measured on
        Girkmann in verification/results/girkmann_report.md).
    volumetric : {"seed", "consistent"}
        Volumetric law. "seed": docs/formulation.md 3 (eq. 13, free-volume correction).
        "consistent": Green-Gauss strain with linearly exact shared face values and the
        traction condition on free faces (:mod:`dem_static.laws.consistent`): the affine patch
        test is exact on any Voronoi cells. In axisymmetric mode it implies hoop="cell" and
        the r-weighted springs (C7) and traction torques (C8) of that module.
    """
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; choose one of {list(MODES)}")
    if not (np.isfinite(thickness) and thickness > 0):
        raise ValueError(f"thickness must be a finite number > 0, got {thickness!r}")
    if not (np.isfinite(beta) and beta >= 0):
        raise ValueError(f"beta must be a finite number >= 0, got {beta!r}")
    if hoop not in (None, "seed", "cell"):
        raise ValueError(f"unknown hoop law {hoop!r}; choose 'seed' or 'cell'")
    if volumetric not in VOLUMETRIC_LAWS:
        raise ValueError(f"unknown volumetric law {volumetric!r}; choose 'seed' or "
                         "'consistent'")
    if hoop is None:
        hoop = "cell" if volumetric == "consistent" else "seed"
    if mode == "axisymmetric" and volumetric == "consistent" and hoop == "seed":
        raise ValueError("the consistent volumetric law needs the cell hoop law in "
                         "axisymmetric mode (its affine patch test is exact only with it); "
                         "use hoop='cell', or volumetric='seed' for the paper's laws")
    _check_tessellation(tess, mode)
    E, nu, density = _particle_materials(tess, materials)
    _warn_extremes(tess, mode, E, nu, volumetric)

    x = np.asarray(tess.seeds, float)
    i, j = (np.asarray(tess.link_cells[:, k], np.int64) for k in (0, 1))
    d = take_rows(x, j) - take_rows(x, i)
    D = np.hypot(d[:, 0], d[:, 1])                                   # eq. 2
    n = d / D[:, None]                                               # eq. 1
    c = np.asarray(tess.link_centroid, float)
    ell = np.asarray(tess.link_length, float)
    face_c = np.asarray(tess.face_centroid, float)
    face_ell = np.asarray(tess.face_length, float)
    A = np.asarray(tess.area, float)
    axi = mode == "axisymmetric"
    w_link = c[:, 0] if axi else thickness
    w_face = face_c[:, 0] if axi else thickness
    S = ell * w_link
    I = w_link * ell**3 / 12.0
    face_S = face_ell * w_face
    face_h = np.asarray(tess.face_distance, float)
    face_cell = np.asarray(tess.face_cell, np.int64)

    K_s = laws.spring_modulus(E, nu)
    k_spring = laws.spring_stiffness(K_s[i], K_s[j], S, D)
    k_flex = laws.flexion_stiffness(beta, E[i], E[j], I, D)
    N = x.shape[0]
    V_c_links = (np.bincount(i, 0.5 * D * S, N) + np.bincount(j, 0.5 * D * S, N)) / DIM  # eq. 4
    face_volume = face_h * face_S / DIM
    V = A * x[:, 0] if axi else A * thickness
    offsets = np.asarray(tess.cell_offsets, np.int64)
    vertices = np.asarray(tess.cell_vertices, float)
    if axi:                     # w = r: the fan rule, exact for w linear in x
        w_area, w_x = weighted_moments(offsets, vertices, lambda q: q[:, 0])
        weight_centroid = w_x / w_area[:, None]
    else:                       # w constant: the area centroid (shoelace)
        area, moment = areas_and_moments(offsets, vertices)
        weight_centroid = moment / area[:, None]
    model = Model(
        mode=mode, thickness=float(thickness), beta=float(beta), tags=tuple(tess.tags),
        region_names=tuple(tess.region_names), x=x, region=np.asarray(tess.region, np.int64),
        A=A, V=V, r=x[:, 0].copy(),
        weight_area=np.asarray(tess.cell_r_area, float) if axi else A * thickness,
        E=E, nu=nu, density=density, K_s=K_s, lam=laws.lame_lambda(E, nu, mode),
        mu=K_s / 2.0, c_free=laws.free_volume_coefficient(nu, mode), V_c_links=V_c_links,
        V_c=None, V_F=None, phi=None, g=None,
        link_i=i, link_j=j, D=D, n=n, c=c, S=S, I=I, k_spring=k_spring, k_flex=k_flex,
        link_tag=np.asarray(tess.link_tag, np.int64),
        face_cell=face_cell, face_tag=np.asarray(tess.face_tag, np.int64), face_c=face_c,
        face_n=np.asarray(tess.face_normal, float), face_S=face_S, face_h=face_h,
        face_volume=face_volume, k_wall=laws.wall_stiffness(K_s[face_cell], face_S, face_h),
        cell_offsets=offsets, cell_vertices=vertices, weight_centroid=weight_centroid)
    model.V_c, model.V_F, model.phi, model.g = laws.volume_fractions(
        V_c_links, face_cell, face_volume, np.zeros(model.n_faces, bool), model.c_free)
    if volumetric == "consistent":
        from .laws import consistent
        model.volumetric = "consistent"
        model.cons = consistent.build_geometry(
            x, i, j, n, D, c, ell, S, face_cell, face_c, model.face_n, face_ell, face_S,
            model.weight_area, axi)
    if axi:
        model.hoop = hoop
        model.hoop_d, model.hoop_m = laws.hoop_moments(x, A, offsets, vertices, hoop)
    return model


def _particle_materials(tess, materials):
    names = tuple(tess.region_names)
    if isinstance(materials, Material):
        table = [materials] * max(len(names), int(np.max(tess.region, initial=-1)) + 1)
    elif isinstance(materials, dict):
        unknown = sorted(set(materials) - set(names))
        if unknown:
            raise KeyError(f"unknown region(s) {unknown} in materials; the tessellation has "
                           f"{list(names)}")
        missing = [name for name in names if name not in materials]
        if missing:
            raise KeyError(f"no material for region(s) {missing}")
        bad = [k for k, m in materials.items() if not isinstance(m, Material)]
        if bad:
            raise TypeError(f"materials[{bad[0]!r}] is not a Material")
        table = [materials[name] for name in names]
    else:
        raise TypeError("materials must be a Material or a dict {region name: Material}")
    E = np.array([m.E for m in table], float)
    nu = np.array([m.nu for m in table], float)
    rho = np.array([m.density for m in table], float)
    region = np.asarray(tess.region, np.int64)
    return E[region], nu[region], rho[region]


def _warn_extremes(tess, mode, E, nu, volumetric="seed"):
    """Warnings for inputs that work but lose accuracy (measured in verification/extremes)."""
    if np.any(nu >= 0.49) and volumetric == "seed":
        warnings.warn(
            f"nu = {float(nu.max()):g} is nearly incompressible: the volumetric stiffness "
            f"lambda/mu = {float((2 * nu / (1 - 2 * nu)).max()):.3g} multiplies the "
            "volumetric error of irregular cells (measured on Lloyd cells: patch-test error "
            "0.9 % at nu = 0.49, 4.6 % at 0.4999; lattices stay exact)", UserWarning,
            stacklevel=3)
    if E.max() > 1e6 * E.min():
        warnings.warn(
            f"stiffness contrast E_max/E_min = {float(E.max() / E.min()):.3g} > 1e6: the stiff "
            "region's own strain is resolved only to about contrast x 1e-16 x condition "
            "number (measured: 0.25-0.9 % at 1e6, 40x off at 1e8)", UserWarning, stacklevel=3)
    if mode == "axisymmetric" and volumetric == "seed":
        x = np.asarray(tess.seeds, float)
        near = x[:, 0] < 0.25 * np.sqrt(np.asarray(tess.area, float))
        if near.any():
            warnings.warn(
                f"{int(near.sum())} seeds lie closer to the axis than a quarter of their cell "
                f"size (smallest r = {float(x[near, 0].min()):.3g}): the hoop strain u_r/r at "
                "the seed is then wrong by several %; put the first column at r = h/2",
                UserWarning, stacklevel=3)


def _check_tessellation(tess, mode):
    for name in ("seeds", "area", "cell_r_area", "link_length", "link_centroid",
                 "face_length", "face_centroid", "face_normal", "face_distance"):
        value = np.asarray(getattr(tess, name), float)
        if not np.all(np.isfinite(value)):
            raise ValueError(f"tessellation.{name} contains NaN or infinite values")
    if tess.n_cells == 0:
        raise ValueError("the tessellation has no cells")
    if mode == "axisymmetric" and np.any(tess.seeds[:, 0] <= 0):
        raise ValueError("axisymmetric mode needs every seed at r = x > 0")
    if np.any(np.asarray(tess.area) <= 0):
        raise ValueError("the tessellation has cells of zero or negative area")
    if np.any(np.asarray(tess.face_distance) <= 0):
        raise ValueError("the tessellation has free faces through their seed (h_f <= 0)")
    i, j = tess.link_cells[:, 0], tess.link_cells[:, 1]
    if np.any(np.all(tess.seeds[i] == tess.seeds[j], axis=1)):
        raise ValueError("the tessellation has links between coincident seeds (D_f = 0)")
