"""The package layout's promises: one result type per problem with a verify() that needs
nothing passed back, one verdict vocabulary; the old module paths are gone."""

import importlib
import math

import numpy as np
import pytest

import conegrasp as cg
from conegrasp.verdict import Verdict


@pytest.mark.parametrize("old", ["conegrasp.search", "conegrasp.tolerance", "conegrasp.bounds",
                                 "conegrasp.contacts", "conegrasp.meshes", "conegrasp.view"])
def test_old_module_paths_are_gone(old):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(old)


def test_unknown_module_is_an_import_error():
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("conegrasp.no_such_module")


def test_problem1_verify_needs_nothing(wedge):
    res = cg.solve_problem1(wedge, 1.0, 4.0, n_starts=2)
    v = res.verify()
    assert res.verdict is Verdict.NOT_FORCE_CLOSURE and v.ok
    assert v["placements_in_regions"] is v.placements_in_regions is True
    assert v.certificate.kind == "twist"
    # a placement moved off its region fails the re-check
    bad = cg.Problem1Result(**{**res.__dict__, "placement": res.placement + 10.0})
    assert not bad.verify().placements_in_regions and not bad.verify().ok


def test_problem2_verify_and_one_vocabulary(wedge):
    res = cg.solve_problem2(wedge, 1.0, 4.0, 5e-2)
    v = res.verify()
    assert v.ok and v.rho_s_below_witness and v.witness is not None and v.witness.ok
    assert res.rho_s <= res.rho_s_upper_certified
    assert {row["verdict"] for row in res.iterations} <= {str(x) for x in Verdict}
    # a ρ^S above its own witness radius is refuted by verify()
    over = cg.Problem2Result(**{**res.__dict__, "rho_s": res.rho_s_upper_certified + 1.0})
    assert not over.verify().ok
    assert res.rho_s_lower == -math.inf or res.rho_s_lower >= 0
    assert res.width >= 0


def test_oracle_verdict_is_the_enum(wedge):
    r = cg.Oracle().test(wedge.grasp, 1.0)
    assert isinstance(r.verdict, Verdict) and r.verdict == "force-closure"  # the wedge at rho = 0
    assert r.verdict.force_closure is r.force_closure is True and r.verify().ok


def test_one_problem2_result_type_for_every_root():
    from conegrasp.problem2 import ROOTS

    assert ROOTS == ("bisection", "secant", "certified")
    with pytest.raises(cg.InputError, match="root"):
        cg.solve_problem2(cg.wedge_problem(), 1.0, 4.0, 1e-2, root="newton")


def test_cone_law_is_the_one_margin():
    """Every vectorised form agrees with the reference law on random movements."""
    from conegrasp.cones.margin import cone_law, cone_law_partials, margin_from_movement
    from conegrasp.cones.models import TYPE_CODES, ContactType

    rng = np.random.default_rng(3)
    for ct in ContactType:
        for _ in range(20):
            d = rng.standard_normal(4)
            mu, mus = rng.uniform(0, 1.5), rng.uniform(0, 2)
            z = margin_from_movement(ct, d[:ct.q], mu, mus)
            dt = math.hypot(d[1], d[2]) if ct.q >= 3 else 0.0
            ds = d[3] if ct.q == 4 else 0.0
            assert float(cone_law(TYPE_CODES[ct], d[0], dt, ds, mu, mus)) == pytest.approx(z)
            zz, a, b = cone_law_partials(TYPE_CODES[ct], d[0], dt, ds, mu, mus)
            h = 1e-7
            num_a = (float(cone_law(TYPE_CODES[ct], d[0], dt + h, ds, mu, mus)) - z) / h
            num_b = (float(cone_law(TYPE_CODES[ct], d[0], dt, ds + h, mu, mus)) - z) / h
            assert float(a) == pytest.approx(num_a, abs=1e-5)
            assert float(b) == pytest.approx(num_b, abs=1e-5)


def test_point_margin_is_contact_margins():
    """The regions' single-point float form agrees with the vectorised law (all four
    laws, points far from the origin, twists with no rotation or no translation)."""
    from conegrasp.cones.margin import contact_margins, point_margin
    from conegrasp.cones.models import TYPE_CODES, ContactType

    rng = np.random.default_rng(5)
    for k in range(2000):
        ct = list(ContactType)[k % 4]
        u = rng.standard_normal(6)
        if k % 7 == 0:                # a pure translation, then a pure rotation
            u[slice(3, 6) if k % 14 == 0 else slice(0, 3)] = 0.0
        r = rng.standard_normal(3) * 10.0 ** rng.uniform(-2, 2)
        n = rng.standard_normal(3); n /= np.linalg.norm(n)
        mu, mus = rng.uniform(0, 1.5), rng.uniform(0, 2)
        ref = contact_margins(u, r[None], n[None], np.array([TYPE_CODES[ct]]), np.array([mu]),
                              np.array([mus]))[0]
        scale = np.linalg.norm(u[:3]) + np.linalg.norm(u[3:]) * (1 + np.linalg.norm(r))
        assert point_margin(ct, mu, mus, u, r, n) == pytest.approx(ref, abs=1e-13 * scale)
