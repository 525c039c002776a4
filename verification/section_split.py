"""Section resultants across a straight cut through cells: whole cells against the split share.

A section's link resultant is that of the part made of whole cells. Where the line (2D) or the
plane (3D) splits boundary faces that carry a load, or cells that carry a volume force (body
forces; in axisymmetric mode the hoop force -sigma_tt A e_r of every cell), the loads of those
faces and cells count wholly on one side. :func:`dem_static.post.section_resultants` and
:func:`dem_static.solid.post.section_resultant` move the share beyond the cut across
(``edge``). This study prints the error of both ("whole" = resultant - edge, "split" = the
resultant) against the exact answers:

- Lamé cylinder, axisymmetric slice [1, 2] x [0, 0.5] between rollers, pressure p on the
  bore (graded random Lloyd cells of verification/section_effectivity.py, and lattices):
  cuts z = 0.2, 0.2237 (ending on the bore and the free outer face; Q = 0, N = nu p a^2) and
  r = 1.5, 1.5237 (ending on the rollers; N = sigma_rr r H, Q = 0, M = -sigma_rr r H^2 / 2
  about (r, 0)); errors relative to p r H (M: p r H^2). The same slice with free ends:
  sigma_zz = 0, so the z cuts have N = 0 (fixed by the loads), Q = 0 and M = 0.
- A clamped circular plate (a = 1, t = 0.1) under pressure p on its top face, cuts r = 0.2
  ... 0.7: Q = p r^2 / 2 per radian (fixed by the load), and the largest deviation of
  M_r = M / r from C - (3 + nu) p r^2 / 16 (C fitted), relative to p a^2 / 4.
- 3D: a box [0, 1]^2 x [0, 2] fixed at z = 0 with a shear traction tau on x = 1, and the same
  box under a body force (work-equivalent); cuts z = const: F = the load above the plane.

    python3 -m verification.section_split [--write]   (--write: verification/results/section_split.md)
"""

from __future__ import annotations

import warnings

import numpy as np

from dem_static import run_scene
from dem_static.post import section_resultants
from dem_static.scene import Stages, validate_scene
from dem_static.scene.run import build_problem, solve_problem
from dem_static.solid.post import section_resultant
from verification.common import RESULTS, parser, save
from verification.consistent_study import A_IN, B_OUT, NU, P
from verification.section_effectivity import H_AXI, lame_axi_scene

PLATE = dict(p=1e5, a=1.0, t=0.1)


def solve(data):
    spec = validate_scene(data, "study", check_outputs=False)
    spec.sections = []
    problem, _ = build_problem(spec, Stages())
    return problem, solve_problem(problem, spec)


def lame_lattice(kind, h, volumetric="consistent"):
    d = lame_axi_scene(0.02)
    d["regions"][0]["seeding"] = {"type": "lattice", "kind": kind, "h": h}
    d["volumetric"] = volumetric
    return d


def free_ends(data):
    """The same slice with free ends (one particle held axially): sigma_zz = 0."""
    data["bcs"] = [b for b in data["bcs"] if b["type"] != "roller"]
    data["constraints"] = [{"near": [1.5, 0.25], "uy": 0.0}]
    return data


def free_end_rows(name, data):
    """z cuts of the free-ended slice: N = 0 (fixed by the loads), Q = 0, M = 0."""
    problem, sol = solve(free_ends(data))
    S = P * 1.5 * H_AXI
    out = []
    for z in (0.2, 0.2237):
        r = section_resultants(problem, sol, np.array([[B_OUT + 0.1, z], [A_IN - 0.1, z]]),
                               (1.5, z), normal=(0.0, 1.0))
        out += [(f"z = {z}", "N", (r.N - r.edge[1]) / S, r.N / S),
                (f"z = {z}", "Q", -(r.force[0] - r.edge[0]) / S, r.Q / S),
                (f"z = {z}", "M", (r.moment - r.edge_moment) / (S * H_AXI),
                 r.moment / (S * H_AXI))]
    return [(name, problem.model.n_particles) + row for row in out]


def lame_rows(name, data):
    problem, sol = solve(data)
    k = P * A_IN ** 2 / (B_OUT ** 2 - A_IN ** 2)
    srr = lambda r: k * (1 - B_OUT ** 2 / r ** 2)           # noqa: E731
    S = P * 1.5 * H_AXI
    out = []
    for z in (0.2, 0.2237):
        r = section_resultants(problem, sol, np.array([[B_OUT + 0.1, z], [A_IN - 0.1, z]]),
                               (1.5, z), normal=(0.0, 1.0))
        e = r.edge if r.edge is not None else np.zeros(2)
        out.append((f"z = {z}", "Q", -(r.force[0] - e[0]) / S, r.Q / S))
    for rc in (1.5, 1.5237):
        r = section_resultants(problem, sol, np.array([[rc, -0.1], [rc, H_AXI + 0.1]]),
                               (rc, 0.0))
        e = r.edge if r.edge is not None else np.zeros(2)
        N, M = srr(rc) * rc * H_AXI, -srr(rc) * rc * H_AXI ** 2 / 2
        out += [(f"r = {rc}", "N", (r.N - e[0] - N) / S, (r.N - N) / S),
                (f"r = {rc}", "Q", (r.Q - e[1]) / S, r.Q / S),
                (f"r = {rc}", "M", (r.moment - r.edge_moment - M) / (S * H_AXI),
                 (r.moment - M) / (S * H_AXI))]
    return [(name, problem.model.n_particles) + row for row in out]


def plate(kind, h):
    sd = ({"type": "random", "h": h, "lloyd": 10, "seed": 0} if kind == "random"
          else {"type": "lattice", "kind": kind, "h": h})
    return {"mode": "axisymmetric", "materials": {"s": {"E": 200e9, "nu": NU}},
            "regions": [{"name": "plate", "material": "s",
                         "rectangle": [0.0, 0.0, PLATE["a"], PLATE["t"]],
                         "tags": ["bottom", "rim", "top", "axis"], "seeding": sd}],
            "bcs": [{"tag": "rim", "type": "prescribe", "u": [0.0, 0.0]},
                    {"tag": "top", "type": "pressure", "p": PLATE["p"]}]}


def plate_rows(kind, h):
    problem, sol = solve(plate(kind, h))
    p, t = PLATE["p"], PLATE["t"]
    rs = np.array([0.2, 0.3, 0.4, 0.5, 0.6, 0.7])
    Q, Qw, M, Mw = (np.zeros(len(rs)) for _ in range(4))
    for k, r0 in enumerate(rs):
        r = section_resultants(problem, sol, np.array([[r0, -0.05], [r0, t + 0.05]]),
                               (r0, t / 2))
        Q[k], Qw[k] = r.force[1], r.force[1] - r.edge[1]
        M[k], Mw[k] = r.moment / r0, (r.moment - r.edge_moment) / r0
    load = p * rs ** 2 / 2
    law = -(3 + NU) * p * rs ** 2 / 16

    def dev(m):
        d = m - law
        return np.abs(d - d.mean()).max() / (p * PLATE["a"] ** 2 / 4)
    name = f"plate, {kind} h = {h}"
    n = problem.model.n_particles
    return [(name, n, "r = 0.2 ... 0.7", "Q", np.abs(Qw / load - 1).max(),
             np.abs(Q / load - 1).max()),
            (name, n, "r = 0.2 ... 0.7", "M_r shape", dev(Mw), dev(M)),
            (name, n, "r = 0.2 ... 0.7", "C / p", np.mean(Mw - law) / p, np.mean(M - law) / p)]


def box_rows(seeding, load):
    tau, b = 1e-4, np.array([300.0, 0.0, -1000.0])
    data = {"mode": "3d", "materials": {"steel": {"E": 1e9, "nu": 0.3}},
            "box": {"lo": [0, 0, 0], "hi": [1, 1, 2], "region": "steel", "seeding": seeding},
            "bcs": [{"tag": "zmin", "type": "prescribe"}]}
    if load == "traction":
        data["bcs"].append({"tag": "xmax", "type": "traction", "t": [0, 0, tau]})
    else:
        data["body_forces"] = [{"region": "steel", "b": b.tolist(), "moment": True}]
    r = run_scene(data, write=False)
    out = []
    for z in (1.0, 1.1, 1.537):
        res = section_resultant(r.problem, r.solution, [0.5, 0.5, z], [0, 0, 1])
        F = np.array([0, 0, tau]) * (2 - z) if load == "traction" else b * (2 - z)
        s = np.abs(F).max()
        out.append((f"3D box, {load}, {seeding['type']} h = {seeding['h']}",
                    r.problem.model.n_particles, f"z = {z}", "F",
                    np.abs(res.force - res.edge - F).max() / s, np.abs(res.force - F).max() / s))
    return out


def main(write=False):
    warnings.simplefilter("ignore")
    rows = []
    for h in (0.02, 0.01, 0.005):
        for seed in (0, 1):
            rows += lame_rows(f"Lamé, random h = {h} seed {seed}", lame_axi_scene(h, seed))
    for kind, h in (("hex", 0.05), ("hex", 0.0237), ("square", 0.05), ("square", 0.0237)):
        rows += lame_rows(f"Lamé, {kind} h = {h}", lame_lattice(kind, h))
    for h in (0.02, 0.01):
        rows += free_end_rows(f"Lamé free ends, random h = {h}", lame_axi_scene(h, 0))
    rows += lame_rows("Lamé, random h = 0.01 seed 0, seed law",
                      dict(lame_axi_scene(0.01, 0), volumetric="seed"))
    for kind, h in (("square", 0.0173), ("hex", 0.02), ("random", 0.01), ("random", 0.005)):
        rows += plate_rows(kind, h)
    for sd in ({"type": "random", "h": 0.25, "lloyd": 5}, {"type": "cubic", "h": 0.25},
               {"type": "random", "h": 0.125, "lloyd": 5}):
        rows += box_rows(sd, "traction")
    for sd in ({"type": "random", "h": 0.25, "lloyd": 5}, {"type": "bcc", "h": 0.25}):
        rows += box_rows(sd, "body force")
    lines = ["| case | N | cut | quantity | whole cells | split share |", "|---|---|---|---|---|---|"]
    for name, n, cut, q, before, after in rows:
        lines.append(f"| {name} | {n} | {cut} | {q} | {before:+.2e} | {after:+.2e} |")
    text = "\n".join(lines)
    print(text)
    save(RESULTS / "section_split.md",
         "Errors of section resultants, whole cells against the split share "
         "(`python3 -m verification.section_split`; docs/stresses.md).\n\n" + text + "\n", write)


if __name__ == "__main__":
    main(parser(__doc__, write="verification/results/section_split.md").parse_args().write)
