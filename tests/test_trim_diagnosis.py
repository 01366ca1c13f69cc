"""Why a trim does not converge: the MegAWES gravity form reeling out (issue #20).

With gravity at the top of the circle the reel-out's sideslip grows with v_r, the fin
(NACA 0012, a ``delta_cl`` rudder) flies at a growing α, and the rudder's Δc_l cancels
its lift; the fin tips reach the section's c_l maximum, where their Kutta–Joukowski
equation folds. Past it the Γ problem has no attached-flow root and no trim exists on
that branch: the diagnosis must say so, naming the fin, its tip panels and the rudder.
"""

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import awevsm
import awevsm.flight as T
from awevsm.flight.balance import kinematics
from awevsm.flight.problem import effective_problem
from awevsm.vsm.geometry import surface_slices
from awevsm.vsm.sections import STALL_MARGIN_DEG, section_report

OPTS = T.TrimOptions(gravity=True)

#: The megawes of issue #20 (before issue #31 retuned the built-in kite to the published
#: derivative sets): the fin stall and fold below are this geometry's.
KITE = Path(__file__).parent / "data" / "kites" / "megawes-issue20.toml"


def _table_cl_max():
    """The NACA 0012 table's δ = 0 c_l maximum, by a parabola through its largest point
    and its neighbours: (α [deg], c_l)."""
    path = resources.files("awevsm.io.data.polars") / "naca0012.csv"
    rows = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    d = np.array([[float(v) for v in ln.split(",")[:3]] for ln in rows[1:]])  # alpha_deg, delta_deg, cl
    d = d[(d[:, 1] == 0.0) & (d[:, 0] > 0)]
    k = int(np.argmax(d[:, 2]))
    a, c = d[k - 1 : k + 2, 0], d[k - 1 : k + 2, 2]
    p = np.polyfit(a, c, 2)
    am = -p[1] / (2 * p[0])
    return am, np.polyval(p, am)


def _report(kite, cond, r):
    c, o = effective_problem(cond, OPTS)
    kin = kinematics(kite, c, np.asarray(r.x), o)
    res = awevsm.solve(kin["kite_cg"], kin["state"], o.solver)
    return section_report(kin["kite_cg"], kin["state"], res.gamma, o.solver)


@pytest.fixture(scope="module")
def kite():
    return awevsm.load_kite(KITE).with_panels((16, 8, 4))


@pytest.fixture(scope="module")
def cond(kite):
    return T.TrimConditions.create(kite, wind=15.0)


def test_fin_tips_stall_and_the_diagnosis_names_them(kite, cond):
    c4 = cond.replace(reel_out=4.0)
    r = T.trim(kite, c4, OPTS)
    assert not bool(r.converged) and not bool(r.aero_converged)
    d = T.trim_diagnosis(kite, c4, r, OPTS)
    fin = surface_slices(kite.spec)["vt"]
    assert d.reason == "section_stall"
    assert d.surfaces == ("vt",)
    assert set(d.panels) == {fin.start, fin.stop - 1}  # the fin's two tips
    assert d.controls == {"rudder": pytest.approx(float(r.x[5]), rel=1e-12)}
    s = d.sections
    tips = np.array(d.panels)
    # The extremum the report finds is the table's own c_l maximum.
    am, cm = _table_cl_max()
    np.testing.assert_allclose(np.degrees(s.alpha_stall[tips]), am, atol=0.05)
    np.testing.assert_allclose(s.cl_stall[tips], cm, atol=2e-4)
    # At or past it: α_eff no more than the margin short of it, c_l pinned at the
    # maximum the rudder's Δc_l leaves (c_l,max + Δc_l, which is negative here).
    assert np.all(np.degrees(s.alpha_eff[tips]) >= am - STALL_MARGIN_DEG)
    assert np.all(s.cl[tips] <= cm + s.delta_cl[tips] + 1e-9)
    np.testing.assert_allclose(s.delta_cl[tips], -float(r.x[5]), rtol=1e-12)
    # Their own equations have no root (F keeps its sign along their Γ), and the
    # Γ solve's largest residuals are theirs.
    assert np.all(s.no_root_own[tips])
    assert np.all(s.residual[tips] > 1e3 * s.tol)
    assert set(np.argsort(s.residual)[-2:]) == set(tips)


def test_converged_trim_fin_below_stall(kite, cond):
    c3 = cond.replace(reel_out=3.0)
    r = T.trim(kite, c3, OPTS)
    assert bool(r.converged)
    assert T.trim_diagnosis(kite, c3, r, OPTS).reason == "converged"
    s = _report(kite, c3, r)
    assert s.residual.max() <= s.tol
    fin = surface_slices(kite.spec)["vt"]
    am, _ = _table_cl_max()
    # The fin is loaded toward its stall but short of it, on the attached branch.
    assert np.all(np.degrees(s.alpha_eff[fin]) < am - STALL_MARGIN_DEG)
    assert np.all(s.slope[fin] > 0) and np.all(s.diagonal > 0)
    assert not s.stalled[fin].any()


@pytest.mark.slow
def test_fold_where_the_trims_stop():
    """46 panels (the benchmark's kite): warm-started trims over v_r. The fin tips' own
    ∂F/∂Γ falls to zero as √(v* − v_r), a saddle-node fold of the Γ problem; v* from
    the last two converged points lies between them and the first trim that fails.
    The continuation starts at v_r 2.00 from the default guess and is warm-started from
    there: near the fold, whether Levenberg-Marquardt from the default guess (its rudder
    far from the trim's) comes back from the fin tips' stall depends on rounding (3.00
    and 2.80 stopped in some builds)."""
    kite = awevsm.load_kite(KITE)
    cond = T.TrimConditions.create(kite, wind=15.0)
    fin = surface_slices(kite.spec)["vt"]
    tips = [fin.start, fin.stop - 1]
    r = T.trim(kite, cond.replace(reel_out=2.00), OPTS)
    assert bool(r.converged)
    r = T.trim(kite, cond.replace(reel_out=2.80), OPTS, guess=np.asarray(r.x))
    assert bool(r.converged)
    x, vs, d2 = np.asarray(r.x), (3.00, 3.04, 3.08), []
    for v in vs:
        c = cond.replace(reel_out=v)
        r = T.trim(kite, c, OPTS, guess=x)
        assert bool(r.converged), v
        x = np.asarray(r.x)
        d2.append(_report(kite, c, r).diagonal[tips] ** 2)
    d2 = np.array(d2)
    assert np.all(np.diff(d2, axis=0) < 0)
    v_star = vs[-1] - d2[-1] * (vs[-1] - vs[-2]) / (d2[-1] - d2[-2])
    assert np.all((v_star > 3.08) & (v_star < 3.10)), v_star
    c = cond.replace(reel_out=3.10)
    r = T.trim(kite, c, OPTS, guess=x)
    assert not bool(r.converged)
    assert T.trim_diagnosis(kite, c, r, OPTS).surfaces == ("vt",)
