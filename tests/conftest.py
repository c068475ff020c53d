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


# ---------------------------------------------------------------------------
# tests that need an optional extra skip on an install without it (a core install runs the
# rest): module or test-id prefix -> extra
# ---------------------------------------------------------------------------

NEEDS_EXTRA = {
    "tests/batch/test_batch.py": "batch",
    "tests/batch/test_quality_batch.py": "batch",
    "tests/batch/test_gravity.py::test_batch_gravity": "batch",
    "tests/batch/test_gravity.py::test_cli_gravity": "batch",
    "tests/batch/test_gripper.py::test_pad_that_grazes": "batch",
    "tests/surfaces/test_mesh_path.py::test_repairable_mesh_scores_in_batch": "batch",
    "tests/surfaces/test_mesh_path.py::test_batch_row": "batch",
    "tests/surfaces/test_mesh_path.py::test_check_far_from_the_crossing": "view",
    "tests/proof/test_proof.py::test_law_proven_radius_below_every_witness": "batch",   # ray casts
    "tests/report/test_view.py": "view",
}


def pytest_collection_modifyitems(config, items):
    from conegrasp.extras import EXTRAS, installed

    missing = {name for name, mods in EXTRAS.items() if not all(installed(m) for m in mods)}
    if not missing:
        return
    for item in items:
        nodeid = item.nodeid.replace("\\", "/")
        for prefix, extra in NEEDS_EXTRA.items():
            if nodeid.startswith(prefix) and extra in missing:
                item.add_marker(pytest.mark.skip(reason=f"needs the [{extra}] extra"))
                break
