"""Fixtures shared by the test modules.

The paper's Example 1 (the wedge) is used by most files, as an
:class:`~conegrasp.uncertain.UncertainGrasp` (contacts sliding on the wedge's
faces), as its nominal :class:`~conegrasp.grasp.Grasp`, and on a triangle
mesh of the same wedge. These objects are frozen dataclasses that no test
changes, so one instance serves the whole session.
"""

from __future__ import annotations

import pytest

from conegrasp.data.examples import wedge_problem
from conegrasp.data.test_objects import wedge_mesh_problem


@pytest.fixture(scope="session")
def wedge():
    """Example 1: seven contacts, each sliding in its face of the wedge (planes)."""
    return wedge_problem()


@pytest.fixture(scope="session")
def wedge_grasp(wedge):
    """Example 1's nominal grasp (fixed contacts, nominal friction)."""
    return wedge.grasp


@pytest.fixture(scope="session")
def wedge_on_mesh():
    """Example 1 with the contacts sliding on a triangle mesh of the wedge."""
    return wedge_mesh_problem()


@pytest.fixture(scope="session", params=["planes", "mesh"])
def wedge_planes_or_mesh(request):
    """Example 1 on planes, then on the wedge mesh (tests that must hold for both)."""
    return request.getfixturevalue("wedge" if request.param == "planes" else "wedge_on_mesh")
