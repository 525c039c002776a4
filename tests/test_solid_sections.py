"""3D planar sections (dem_static/solid/post.py): the share of the loads of the boundary faces
the plane splits is moved across it, so a resultant the loads fix is exact to round-off."""

import warnings

import numpy as np
import pytest

from dem_static import run_scene
from dem_static.solid.post import section_resultant

TAU = 1e-4


def sheared_box(seeding):
    """[0, 1] x [0, 1] x [0, 2] fixed at z = 0, shear traction (0, 0, tau) on x = 1."""
    return {"mode": "3d", "materials": {"steel": {"E": 1.0, "nu": 0.3}},
            "box": {"lo": [0, 0, 0], "hi": [1, 1, 2], "region": "steel", "seeding": seeding},
            "bcs": [{"tag": "zmin", "type": "prescribe"},
                    {"tag": "xmax", "type": "traction", "t": [0, 0, TAU]}]}


@pytest.mark.parametrize("seeding,z", [({"type": "random", "h": 0.25, "lloyd": 5}, 1.0),
                                       ({"type": "random", "h": 0.25, "lloyd": 5}, 1.5),
                                       ({"type": "cubic", "h": 0.25}, 1.1)])
def test_plane_ending_on_a_loaded_face_carries_the_load_beyond_it(seeding, z):
    """The cut z on the part below, from the part above: the traction on x = 1 above z,
    F_z = tau (2 - z), M_y = -tau (2 - z) / 2 about (0.5, 0.5, z), to round-off. With whole
    cells the split faces' load counted on one side: 3.5 % and 9.9 % off (random, h =
    0.25), and 11 % on the cubic lattice (z = 1.1 splits its layer of side faces)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_scene(sheared_box(seeding), write=False)
    res = section_resultant(r.problem, r.solution, [0.5, 0.5, z], [0, 0, 1])
    load = TAU * (2 - z)
    assert res.force[2] == pytest.approx(load, rel=1e-9)
    assert res.moment[1] == pytest.approx(-0.5 * load, rel=1e-9)
    assert abs(res.force[2] - res.edge[2] - load) > 2e-2 * load


def test_plane_through_a_layer_of_seeds_counts_them_in_front():
    """A cubic lattice cut through a layer of seeds: the seeds on the plane belong to the
    front (as the part does), so the links from them to the back cross it; before, they
    crossed nothing: no link was found and F_z was 74 % off."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_scene(sheared_box({"type": "cubic", "h": 0.25}),
                      write=False)
    m = r.problem.model
    z = float(np.unique(np.round(m.x[:, 2], 12))[3])          # the 4th layer of seeds
    res = section_resultant(r.problem, r.solution, [0.5, 0.5, z], [0, 0, 1])
    assert len(res.links) == 16
    assert res.force[2] == pytest.approx(TAU * (2 - z), rel=1e-9)


@pytest.mark.parametrize("kind,z", [("random", 1.1), ("bcc", 1.0), ("cubic", 1.1)])
def test_plane_through_cells_under_a_body_force_takes_their_split_share(kind, z):
    """A column under a body force b (work-equivalent, moment = true), fixed at its base: the
    cut z on the part below from the part above carries the load above the plane, b (2 - z),
    and its moment, to round-off. With whole cells: 1.7 % (random), 3.6 % (bcc), 11 %
    (cubic) off."""
    b = np.array([300.0, 0.0, -1000.0])
    sd = {"type": kind, "h": 0.25} | ({"lloyd": 5} if kind == "random" else {})
    scene = {"mode": "3d", "materials": {"steel": {"E": 1e9, "nu": 0.3}},
             "box": {"lo": [0, 0, 0], "hi": [1, 1, 2], "region": "steel", "seeding": sd},
             "bcs": [{"tag": "zmin", "type": "prescribe"}],
             "body_forces": [{"region": "steel", "b": b.tolist(), "moment": True}]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_scene(scene, write=False)
    res = section_resultant(r.problem, r.solution, [0.5, 0.5, z], [0, 0, 1])
    F = b * (2 - z)
    M = np.array([0.0, 0.5 * (2 - z) * F[0], 0.0])
    scale = np.abs(F).max()
    assert np.abs(res.force - F).max() < 1e-10 * scale
    assert np.abs(res.moment - M).max() < 1e-10 * scale
    assert np.abs(res.force - res.edge - F).max() > 1e-2 * scale
