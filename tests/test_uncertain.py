"""UncertainGrasp (conegrasp.uncertain): a grasp, its surfaces, its regions and radius bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _randgrasps import random_rotation

from conegrasp.cones.models import Contact
from conegrasp.errors import InputError, RegionError
from conegrasp.grasp import MAX_LENGTH, Grasp
from conegrasp.surfaces import Cylinder, DiscRegion, FixedRegion, Plane
from conegrasp.uncertain import UncertainGrasp

# three contacts on the faces z = 0 (a 20 × 20 square), x = 10 (unbounded) and one fixed
SQUARE = [[-10.0, -10.0, 0.0], [10.0, -10.0, 0.0], [10.0, 10.0, 0.0], [-10.0, 10.0, 0.0]]
CONTACTS = (Contact("PCwF", [2.0, 0.0, 0.0], [0, 0, 1], 0.5, where="contacts[0]"),
            Contact("SFCe", [10.0, 1.0, 5.0], [-1, 0, 0], 0.4, 0.3, where="contacts[1]"),
            Contact("FPC", [0.0, 3.0, 8.0], [0, -1, 0], where="contacts[2]"))
GRASP = Grasp(CONTACTS, "three")


def three(hint=None, allow_singular=False, bounded=True):
    c0, c1, _ = CONTACTS
    return UncertainGrasp(GRASP, (Plane(c0.position, c0.normal, SQUARE if bounded else None),
                                  Plane(c1.position, c1.normal), None),
                          rho_upper_hint=hint, name="three", allow_singular=allow_singular)


def test_construction_defaults():
    P = UncertainGrasp(GRASP)
    assert P.m == 3 and P.surfaces == (None, None, None)
    assert P.units == "mm" and P.mesh_repairs == () and P.rho_upper_hint is None
    assert three().surfaces[2] is None and isinstance(three().surfaces[0], Plane)
    # lists are taken as tuples; the object is frozen
    Q = UncertainGrasp(GRASP, [None, None, None])
    assert isinstance(Q.surfaces, tuple)
    with pytest.raises(AttributeError):
        Q.name = "x"


def test_construction_errors():
    with pytest.raises(ValueError, match="one surface"):
        UncertainGrasp(GRASP, (None, None))
    with pytest.raises(ValueError, match="one surface"):
        UncertainGrasp(GRASP, (None,) * 4)


def test_regions_by_surface():
    P = three()
    rgs = P.regions(1.5)
    assert [type(r) for r in rgs] == [DiscRegion, DiscRegion, FixedRegion]
    assert all(np.allclose(r.center, c.position) for r, c in zip(rgs, CONTACTS))
    assert all(np.allclose(r.center_normal, c.normal) for r, c in zip(rgs, CONTACTS))
    assert [r.rho for r in rgs] == [1.5, 1.5, 0.0]      # a fixed contact never moves
    assert [r.dim for r in rgs] == [2, 2, 0]
    # with no surfaces every region is fixed, at any radius
    assert all(isinstance(r, FixedRegion) for r in UncertainGrasp(GRASP).regions(100.0))


@pytest.mark.parametrize("rho, field", [(-1.0, "rho"), (math.nan, "rho"), (math.inf, "rho"),
                                        ("2", "rho"), (2 * MAX_LENGTH, "rho")])
def test_regions_reject_bad_radius(rho, field):
    with pytest.raises(InputError) as e:
        three().regions(rho)
    assert e.value.field == field


def test_region_past_the_bound_names_the_contact():
    with pytest.raises(RegionError) as e:
        three().regions(8.5)            # contact 0 is 8 from the square's edge x = 10
    assert e.value.field == "contacts[0].rho" and e.value.rho_upper == pytest.approx(8.0)
    three().regions(8.0)


def test_radius_bounds_and_their_source():
    P = three()
    assert P.rho_upper_per_contact() == pytest.approx([8.0, math.inf, math.inf])
    assert P.rho_upper_regular() == pytest.approx(8.0)
    assert P.default_rho_upper() == pytest.approx(8.0) and P.rho_upper_source() == "surfaces"
    # a file's hint is used when it is below the regular bound, capped by it otherwise
    assert three(hint=3.0).default_rho_upper() == 3.0 and three(hint=3.0).rho_upper_source() == "file"
    assert three(hint=30.0).default_rho_upper() == pytest.approx(8.0)
    assert three(hint=30.0).rho_upper_source() == "surfaces"
    # regions allowed past singular points: only the hint caps
    assert three(hint=30.0, allow_singular=True).default_rho_upper() == 30.0
    # unbounded everywhere: the grasp's own size
    U = three(bounded=False)
    assert math.isinf(U.rho_upper_regular())
    assert U.default_rho_upper() == pytest.approx(GRASP.scale()) and U.rho_upper_source() == "grasp size"
    assert math.isinf(UncertainGrasp(GRASP).rho_upper_regular())


def test_curved_surface_bound():
    c = Contact("PCwF", [0.0, -5.0, 0.0], [0, 1, 0], 0.5, where="contacts[0]")
    cyl = Cylinder([0, 0, 0], [0, 0, 1], 5.0, length_range=(-3.0, 3.0))
    P = UncertainGrasp(Grasp((c,)), (cyl,))
    ru = P.rho_upper_regular()
    assert 0 < ru <= 3.0 + 1e-9                    # the patch ends 3 above and below
    assert P.regions(0.5 * ru)[0].dim == 2
    with pytest.raises(RegionError):
        P.regions(1.5 * ru)


def test_rigid_motion_moves_everything():
    R, p = random_rotation(7), np.array([3.0, -4.0, 12.0])
    P = three(hint=5.0)
    Q = P.transformed(R, p)
    assert Q.name == P.name and Q.rho_upper_hint == 5.0 and Q.allow_singular == P.allow_singular
    assert np.allclose(Q.grasp.positions, P.grasp.positions @ R.T + p)
    assert np.allclose(Q.grasp.normals, P.grasp.normals @ R.T)
    assert Q.surfaces[2] is None
    assert Q.rho_upper_per_contact() == pytest.approx(P.rho_upper_per_contact())
    for a, b in zip(P.regions(2.0), Q.regions(2.0)):
        assert type(a) is type(b) and np.allclose(b.center, R @ a.center + p)
        if a.dim:
            # the same disc: every point of a's disc, moved, lies in b's
            for q in a.sample(6, np.random.default_rng(0)):
                r = R @ a.evaluate(q)[0] + p
                assert b.contains(r, 1e-9) and abs((r - b.center) @ b.center_normal) < 1e-9


def test_wedge_regions(wedge):
    assert wedge.m == 7 and all(s is not None for s in wedge.surfaces)
    assert all(isinstance(r, DiscRegion) for r in wedge.regions(4.0))
    assert wedge.default_rho_upper() == 4.0 and wedge.rho_upper_source() == "file"
    with pytest.raises(RegionError) as e:
        wedge.regions(6.0)
    assert e.value.field.startswith("contacts[") and e.value.field.endswith("].rho")
