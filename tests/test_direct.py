"""The direct backend's orderings (dem_static/solvers/direct.py): SuperLU's MMD on the
particle graph (the default) and on the DOF graph give the same answer; the particle order
keeps every particle's free DOFs together; a bad ordering name is a clear error."""

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, solve
from dem_static.gallery.lattices import square_lattice
from dem_static.solvers import FreeSystem
from dem_static.solvers.direct import particle_ordering
from meshing import tessellate
from verification.scaling import block_scene


@pytest.fixture(scope="module", params=["lattice", "random"])
def problem(request):
    if request.param == "lattice":
        model = build_model(square_lattice(12, 8, 0.1), Material(1.0e6, 0.3))
    else:
        model = build_model(tessellate(block_scene(600, "random")), Material(1.0e6, 0.3),
                            "plane_strain")
    p = Problem(model)
    p.prescribe("bottom", (0.0, 0.0))
    p.traction("top", (1e3, -2e3))
    p.fix(5, "theta", 1e-5)                  # one more held DOF inside a particle
    return p


def test_both_orderings_give_the_same_answer(problem):
    a = solve(problem, "direct")
    b = solve(problem, "direct", ordering="dofs")
    assert a.info["relative_residual"] < 1e-12
    assert np.abs(a.vector - b.vector).max() < 1e-12 * np.abs(b.vector).max()


def test_the_particle_order_is_a_permutation_keeping_particles_together(problem):
    system = FreeSystem.from_assembled(problem.assemble(), problem.model)
    perm = particle_ordering(system.K_ff, system.free, 3)
    n = int(system.free.sum())
    assert np.array_equal(np.sort(perm), np.arange(n))
    particle = (np.flatnonzero(system.free) // 3)[perm]
    starts = np.flatnonzero(np.r_[True, particle[1:] != particle[:-1]])
    assert len(starts) == len(np.unique(particle))        # each particle one contiguous run


def test_an_unknown_ordering_is_refused(problem):
    with pytest.raises(ValueError, match="unknown ordering 'amd'"):
        solve(problem, "direct", ordering="amd")
