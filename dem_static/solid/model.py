"""The 3D DEM model: per-link, per-particle and per-free-face arrays (docs/formulation-3d.md).

Six DOFs per particle, DOF 6i+k: u_x, u_y, u_z, theta_x, theta_y, theta_z. SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dem_static.laws import free_volume_coefficient, lame_lambda, spring_modulus
from dem_static.laws.solid import DIM, NDOF, traction_strain_shift, volume_fractions  # noqa: F401
from dem_static.materials import Material
from meshing.solid.tessellation import rotational_inertia

DOF_NAMES = ("ux", "uy", "uz", "tx", "ty", "tz")
VOIGT = ("sxx", "syy", "szz", "syz", "sxz", "sxy")    # the particle stress components


@dataclass(eq=False)
class Model3D:
    """Arrays of a 3D DEM model (N particles, L links, F free faces).

    ``k_flex`` (L, 3, 3) is the rotational stiffness beta (E J_b + G_t J_t)/D of each link
    (bending about the two in-face axes, torsion about n; eq. 3D-6), G_t = G the shear
    modulus by default (``torsion = "shear"``) or tau E for a number ``torsion = tau``. ``V_c, V_F, phi, g`` are
    those of the bare model (every free face free); a problem with walls recomputes them.
    """

    beta: float
    torsion: object          # "shear" (G J_t / D, the default) or a factor tau of E
    tags: tuple
    region_names: tuple
    x: np.ndarray           # (N, 3) seeds
    region: np.ndarray
    V: np.ndarray           # (N,) cell volume
    E: np.ndarray
    nu: np.ndarray
    K_s: np.ndarray         # eq. 16
    lam: np.ndarray         # eq. 17
    mu: np.ndarray
    c_free: np.ndarray      # nu / (1 - 2 nu), eq. 8
    V_c_links: np.ndarray   # eq. 4 over particle-particle links
    V_c: np.ndarray
    V_F: np.ndarray
    phi: np.ndarray
    g: np.ndarray
    link_i: np.ndarray
    link_j: np.ndarray
    D: np.ndarray           # eq. 2
    n: np.ndarray           # eq. 1
    c: np.ndarray
    S: np.ndarray
    J_b: np.ndarray         # (L, 3, 3) bending part of the face's rotational inertia
    J_t: np.ndarray         # (L, 3, 3) torsion part (polar moment) n n
    k_spring: np.ndarray    # K_s S / D
    k_flex: np.ndarray      # (L, 3, 3)
    face_cell: np.ndarray
    face_tag: np.ndarray
    face_c: np.ndarray
    face_n: np.ndarray
    face_S: np.ndarray
    face_h: np.ndarray
    face_volume: np.ndarray  # (1/3) h S
    k_wall: np.ndarray       # K_s S / h
    centroid: np.ndarray | None = None   # (N, 3) cell centroids
    volumetric: str = "consistent"       # "consistent" (S1-S6) or "seed" (eqs. 3D-8..13)
    cons: object = None                  # ConsistentGeometry3D of the consistent law
    tessellation: object = None          # the Tessellation3D (its polyhedra, for VTK)

    dim = 3                 # the 2D model (dem_static.model.Model) has 2
    dof_names = DOF_NAMES
    ndof = NDOF
    stress_components = VOIGT
    normal_stresses = (0, 1, 2)
    shear_stresses = (3, 4, 5)
    mode = "3d"
    axisymmetric = False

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
    def n_dofs(self) -> int:
        return NDOF * self.n_particles

    @property
    def cell_size(self) -> np.ndarray:
        return np.cbrt(self.V)

    @property
    def weight_area(self) -> np.ndarray:
        """The cell volumes V_i: what a body force b gives the particle, b V_i (the 2D
        model's name, there the w-weighted area)."""
        return self.V

    @property
    def weight_centroid(self) -> np.ndarray:
        """The cell centroids (N, 3), where a body force acts (the seeds when unknown)."""
        return self.x if self.centroid is None else self.centroid


VOLUMETRIC = ("consistent", "seed")


TORSION = "shear"


def build_model3d(tess, materials, beta=1.0, torsion=TORSION, volumetric="consistent") -> Model3D:
    """The 3D model of a :class:`meshing.solid.Tessellation3D`.

    materials : Material or {region name: Material}
    beta : flexion coefficient (Mka3D: 1), as in 2D.
    torsion : "shear" (default): the torsion part of the link is a shaft of length D and
        polar moment J_t twisted by n.(theta_j - theta_i), stiffness beta G J_t / D with the
        shear modulus G = E / (2 (1 + nu)) (eq. 3D-6; verified against Saint-Venant,
        docs/formulation-3d.md); a number tau gives beta tau E J_t / D instead (tau = 1: the
        full rotational inertia tensor J = tr(Q) I - Q on the modulus E, the former default).
    volumetric : "consistent" (default: the Green-Gauss trace with linearly exact face values
        and the traction condition on free faces, :mod:`dem_static.laws.solid_consistent`;
        affine patch exact on any cells) or "seed" (the seed's eq. 13 with the factor-3
        free-volume correction).
    """
    if volumetric not in VOLUMETRIC:
        raise ValueError(f"unknown volumetric law {volumetric!r}; choose one of "
                         f"{list(VOLUMETRIC)}")
    if not (np.isfinite(beta) and beta >= 0):
        raise ValueError(f"beta must be a finite number >= 0, got {beta!r}")
    if torsion != TORSION and not (isinstance(torsion, (int, float)) and np.isfinite(torsion)
                                   and torsion >= 0):
        raise ValueError(f"torsion must be \"{TORSION}\" or a finite number >= 0, got "
                         f"{torsion!r}")
    _check(tess)
    E, nu = _materials(tess, materials)
    x = np.asarray(tess.seeds, float)
    i = np.asarray(tess.link_cells[:, 0], np.int64)
    j = np.asarray(tess.link_cells[:, 1], np.int64)
    d = x[j] - x[i]
    D = np.linalg.norm(d, axis=1)                                   # eq. 2
    n = d / D[:, None]                                              # eq. 1
    S = np.asarray(tess.link_area, float)
    J_b, J_t = rotational_inertia(np.asarray(tess.link_moment, float), n)
    K_s = spring_modulus(E, nu)                                     # eq. 16
    k_spring = _series(K_s[i], K_s[j]) * S / D
    G_t = (_series(K_s[i], K_s[j]) / 2.0 if torsion == TORSION            # G = K_s / 2
           else torsion * _series(E[i], E[j]))
    k_flex = beta * (_series(E[i], E[j])[:, None, None] * J_b
                     + G_t[:, None, None] * J_t) / D[:, None, None]      # eq. 3D-6
    N = len(x)
    V_c_links = (np.bincount(i, 0.5 * D * S, N) + np.bincount(j, 0.5 * D * S, N)) / DIM  # eq. 4
    face_cell = np.asarray(tess.face_cell, np.int64)
    face_S = np.asarray(tess.face_area, float)
    face_h = np.asarray(tess.face_distance, float)
    m = Model3D(
        beta=float(beta), torsion=torsion if torsion == TORSION else float(torsion), tags=tuple(tess.tags),
        region_names=tuple(tess.region_names), x=x, region=np.asarray(tess.region, np.int64),
        V=np.asarray(tess.volume, float), E=E, nu=nu, K_s=K_s,
        lam=lame_lambda(E, nu), mu=K_s / 2.0, c_free=free_volume_coefficient(nu),
        V_c_links=V_c_links, V_c=None, V_F=None, phi=None, g=None, link_i=i, link_j=j, D=D,
        n=n, c=np.asarray(tess.link_centroid, float), S=S, J_b=J_b, J_t=J_t,
        k_spring=k_spring, k_flex=k_flex, face_cell=face_cell,
        face_tag=np.asarray(tess.face_tag, np.int64),
        face_c=np.asarray(tess.face_centroid, float),
        face_n=np.asarray(tess.face_normal, float), face_S=face_S, face_h=face_h,
        face_volume=face_h * face_S / DIM, k_wall=K_s[face_cell] * face_S / face_h,
        centroid=(None if getattr(tess, "centroid", None) is None
                  else np.asarray(tess.centroid, float)), volumetric=volumetric,
        tessellation=tess)
    if volumetric == "consistent":
        from dem_static.laws.solid_consistent import build_geometry
        m.cons = build_geometry(x, i, j, n, D, m.c, S)
    m.V_c, m.V_F, m.phi, m.g = volume_fractions(m, np.zeros(m.n_faces, bool))
    return m


def _series(a, b):
    return np.where(a == b, a, 2.0 * a * b / (a + b))


def _materials(tess, materials):
    names = tuple(tess.region_names)
    if isinstance(materials, Material):
        table = [materials] * max(len(names), int(np.max(tess.region, initial=-1)) + 1)
    elif isinstance(materials, dict):
        missing = [k for k in names if k not in materials]
        unknown = sorted(set(materials) - set(names))
        if missing or unknown:
            raise KeyError(f"materials: missing {missing}, unknown {unknown}; regions "
                           f"{list(names)}")
        table = [materials[k] for k in names]
    else:
        raise TypeError("materials must be a Material or a dict {region name: Material}")
    E = np.array([m.E for m in table], float)
    nu = np.array([m.nu for m in table], float)
    r = np.asarray(tess.region, np.int64)
    return E[r], nu[r]


def _check(tess):
    for name in ("seeds", "volume", "link_area", "link_centroid", "face_area",
                 "face_centroid", "face_normal", "face_distance"):
        if not np.all(np.isfinite(np.asarray(getattr(tess, name), float))):
            raise ValueError(f"tessellation.{name} contains NaN or infinite values")
    if tess.n_cells == 0:
        raise ValueError("the tessellation has no cells")
    if np.any(np.asarray(tess.volume) <= 0):
        raise ValueError("the tessellation has cells of zero or negative volume")
    if np.any(np.asarray(tess.face_distance) <= 0):
        raise ValueError("the tessellation has free faces through their seed (h <= 0)")
    i, j = tess.link_cells[:, 0], tess.link_cells[:, 1]
    if np.any(np.all(tess.seeds[i] == tess.seeds[j], axis=1)):
        raise ValueError("the tessellation has links between coincident seeds (D = 0)")
