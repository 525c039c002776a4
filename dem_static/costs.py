"""Predicted CPU seconds of the solver backends: the cost model of ``solver="auto"`` and of
the up-front scene estimate, its constants in one place (:data:`COSTS`).

:func:`predict` takes a model's features (``dem_static.solvers.cost_features`` from a model,
``dem_static.limits.estimate_scene`` from a scene before meshing):

- ``dim`` 2 or 3, ``N`` particles;
- ``w``: particles across the narrowest dimension (2D: 2 N / free faces, at most sqrt(N); a
  block ~sqrt(N)/2, a shell of m layers ~m);
- ``mode``: the model's (``"axisymmetric"`` multiplies amg's cost by ``v_axisymmetric``:
  37-46 CG iterations on the Girkmann meshes against 12-15 on the blocks);
- ``law``: ``"none"`` when nu = 0 everywhere (no volumetric term), else the volumetric law,
  ``"seed"`` (its 2-ring coupling: about 50 nonzeros per row) or ``"consistent"`` (about 31).

The forms (CPU seconds, all threads):

    2D direct  (SuperLU)  c N^a w^b v_law            (nested dissection: N^1.5 on a block)
    2D pardiso            (o + c N^1.2) v            (o: loading MKL; v for nu != 0)
    2D amg                (o + c N^a (1 + t / w)) v_law v_mode (more iterations on thin members)
    3D direct / pardiso   c N^a w^b                  (w = 3 N / free faces, at most N^(1/3))
    3D amg                c N^a (1 + t / w)          (a wedge one cell thick: w ~ 1.3)

``v_none`` = 1, ``v_mode`` = ``v_axisymmetric`` in axisymmetric mode, else 1. The constants between the FITTED markers are written by
``python3 -m verification.bench_auto --write-constants`` (direct against amg, medians of 3 on
the 2-core machine, table in verification/results/auto_bench.md); pardiso's are the former fit
of verification/bench_backends.py (docs/solvers.md), not refitted there.
"""

from __future__ import annotations

# FITTED BEGIN (python3 -m verification.bench_auto --write-constants)
COSTS = {
    '2d': {
        'direct': {'a': 1.15, 'b': 0.493, 'c': 1.63e-06, 'v_consistent': 3.3, 'v_seed': 3.68},
        'amg': {'a': 1.04, 'c': 1.54e-05, 'o': 0.0268, 't': 1.0, 'v_axisymmetric': 1.98, 'v_consistent': 1.96, 'v_seed': 2.21},
    },
    '3d': {
        'direct': {'a': 1.43, 'b': 2.16, 'c': 1.12e-06},
        'amg': {'a': 1.2, 'c': 4.16e-05, 't': 0.653},
    },
}
# FITTED END
PARDISO = dict(o=0.5, c=3.1e-6, v=2.3)
LAWS = ("none", "seed", "consistent")


def predict(features: dict, constants: dict | None = None) -> dict:
    """{backend: predicted CPU seconds} for ``direct``, ``pardiso`` and ``amg`` (see the
    module docstring; ``constants`` default :data:`COSTS`).

    >>> c = predict(dict(dim=2, N=400, w=10.0, law="none", mode="plane_strain"))
    >>> min(c, key=c.get)
    'direct'
    """
    k = COSTS if constants is None else constants
    N = float(features["N"])
    if features["dim"] == 3:
        d, a = k["3d"]["direct"], k["3d"]["amg"]
        w = max(float(features["w"]), 1.0)
        direct = d["c"] * N ** d["a"] * w ** d["b"]
        return dict(direct=direct, pardiso=direct, amg=a["c"] * N ** a["a"] * (1.0 + a["t"] / w))
    law = features["law"]
    if law not in LAWS:
        raise ValueError(f"unknown law {law!r}; choose one of {LAWS}")
    w = max(float(features["w"]), 1.0)
    d, a = k["2d"]["direct"], k["2d"]["amg"]
    vd = 1.0 if law == "none" else d[f"v_{law}"]
    va = 1.0 if law == "none" else a[f"v_{law}"]
    if features.get("mode") == "axisymmetric":
        va *= a["v_axisymmetric"]
    return dict(direct=d["c"] * N ** d["a"] * w ** d["b"] * vd,
                pardiso=(PARDISO["o"] + PARDISO["c"] * N ** 1.2)
                * (1.0 if law == "none" else PARDISO["v"]),
                amg=(a["o"] + a["c"] * N ** a["a"] * (1.0 + a["t"] / w)) * va)
