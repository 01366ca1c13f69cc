"""awevsm.design (issue 33): the design functions, their gradients through the trim,
known optima (Loyd's reel-out, the pitch where dP/dθ = 0), KKT at the optimum, the CLI.

The fast part checks the pieces that compile nothing large: the tether's design load
against MegAWES' sizing, the mass model's calibration and scaling laws, Loyd's bound and
its optimum, the kite file written back, the input errors. The rest (``slow``) trims and
compiles a design program each. Every reference is computed at run time from the kite
file (the built-in megawes is being retuned: no number of it is written here).
"""

import json
import sys
import tomllib

import numpy as np
import pytest

import awevsm
from awevsm import cli
from awevsm.design import design_load, loyd_power, mass_model, optimise, program, setup
from awevsm.design.kitefile import kite_toml
from awevsm.design.mass import TAIL_LAW, WING_LAW, mass_properties_of, surface_masses
from awevsm.design.variables import apply_variables, parse_variables, variable_value

WIND = 12.0
#: The study's design structure (notebooks/06-kite-design.ipynb, benchmarks/bench_optimise.py):
#: the same variables, constraints and options compile one program, which the persistent
#: test cache shares between these tests and the notebook.
STUDY_VARIABLES = "wing.span,wing.chord,ht.area,vt.area,tails.arm,attachment.x,pitch,reel_out"
STUDY_CONSTRAINTS = ["tension<=design", "stall>=2", "controls<=1", "static_margin>=0.02", "cn_beta>=0"]


@pytest.fixture(scope="module")
def megawes():
    return awevsm.load_kite("megawes")


# ---------------------------------------------------------------------------- fast


def test_design_load_gives_back_megawes_sizing(megawes):
    # MegAWES sized d = sqrt(4 SF F_max/(pi sigma)) from F_max = 0.9 max_lift = 1.66491e6 N
    # (reference-data.md §2.4); the rule inverts it.
    assert float(design_load(0.029720)) == pytest.approx(0.9 * 1.8499e6, rel=1e-4)
    d = float(megawes.params["tether"]["diameter"])
    assert float(design_load(2 * d)) == pytest.approx(4 * float(design_load(d)), rel=1e-14)


def test_mass_model_reproduces_the_kite_file_at_calibration(megawes):
    mm = mass_model(megawes)
    mp = mass_properties_of(mm, megawes, megawes)
    m = megawes.params["mass"]
    assert float(mp["mass"]) == pytest.approx(float(m["mass"]), rel=1e-13)
    np.testing.assert_allclose(mp["cg"], m["cg"], atol=1e-12)
    np.testing.assert_allclose(mp["inertia"], m["inertia"], rtol=1e-12)
    np.testing.assert_allclose(mp["inertia_products"], m["inertia_products"], atol=1e-6)


def test_mass_model_scaling_laws(megawes):
    mm = mass_model(megawes)
    c = awevsm.TrimConditions.create(megawes, wind=WIND)
    vs = parse_variables(megawes, "wing.span,ht.area")
    z0 = np.array([float(variable_value(megawes, c, v)) for v in vs])
    k, _ = apply_variables(megawes, c, vs, z0 * np.array([1.1, 1.2]))
    m0, m1 = surface_masses(mm, megawes), surface_masses(mm, k)
    # A span × 1.1 at fixed chords: S × 1.1 and A × 1.1 -> S^e_S A^e_A = 1.1^(e_S + e_A).
    assert float(m1["wing"] / m0["wing"]) == pytest.approx(1.1 ** sum(WING_LAW), rel=1e-9)
    # The tail's area × 1.2 at constant aspect ratio.
    assert float(m1["ht"] / m0["ht"]) == pytest.approx(1.2 ** TAIL_LAW[0], rel=1e-9)
    mp = mass_properties_of(mm, k, megawes)
    dm = sum(float(m1[s] - m0[s]) for s in m0)
    assert float(mp["mass"]) == pytest.approx(float(megawes.params["mass"]["mass"]) + dm, rel=1e-13)
    assert float(mp["inertia"][0]) > float(megawes.params["mass"]["inertia"][0])  # a longer wing rolls slower


def test_loyd_bound_and_its_optimum():
    rho, S, CL, CD, W = 1.225, 150.0, 1.2, 0.1, 12.0
    exact, loyd = loyd_power(rho, S, CL, CD, W), loyd_power(rho, S, CL, CD, W, exact=False)
    CR = np.hypot(CL, CD)
    assert float(exact / loyd) == pytest.approx(
        (CR / CL) ** 3 * (1 + (CD / CL) ** 2) / 1.0 / (CR / CL) ** 2, rel=1e-12
    )
    # Loyd's model: T v_r = 1/2 rho S C_R (W - v_r)^2 (1 + (CL/CD)^2) v_r peaks at W/3 at the bound.
    v = np.linspace(0.0, W, 120001)
    P = 0.5 * rho * S * CR * (W - v) ** 2 * (1 + (CL / CD) ** 2) * v
    assert v[np.argmax(P)] == pytest.approx(W / 3, abs=1e-4)
    assert P.max() == pytest.approx(float(exact), rel=1e-9)


def test_kite_file_written_back_loads_with_the_design(megawes):
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=3.0)
    vs = parse_variables(
        megawes, "wing.span,wing.chord,tails.arm,attachment.x,tether.diameter,pitch,reel_out"
    )
    z0 = np.array([float(variable_value(megawes, c, v)) for v in vs])
    k, cd = apply_variables(megawes, c, vs, z0 * np.array([1.05, 0.95, 1.02, 1.1, 1.2, 1.0, 1.5]))
    back = awevsm.parse_kite(tomllib.loads(kite_toml("megawes", k, cd)))
    for s, p in k.params.items():
        for q, v in p.items():
            np.testing.assert_allclose(back.params[s][q], v, rtol=1e-12, atol=1e-14, err_msg=f"{s}.{q}")
    assert back.spec.trim_reel_out == pytest.approx(float(cd.reel_out))
    assert back.spec.trim_pitch == pytest.approx(float(cd.pitch))


def test_geometric_constraint_quantities_by_hand(megawes):
    from awevsm.design.functions import first_span_area, tail_volume

    # A rectangular wing, 10 m x 1 m: span 10, area 10, aspect ratio 10, exactly.
    b, S = first_span_area(awevsm.load_kite("rectangular-ar10"))
    assert float(b) == pytest.approx(10.0, rel=1e-13) and float(b**2 / S) == pytest.approx(10.0, rel=1e-13)
    # megawes: the half wing's sections (y = 0, 4.65, 21.235 m) give the span 2 y_tip; its
    # area is the trapezoids' integral to the panels' discretisation (each panel's chord
    # at its station, not at its middle: 5e-4 here).
    w = megawes.params["wing"]
    le, c, th = (np.asarray(w[q]) for q in ("leading_edge", "chord", "twist"))
    b, S = first_span_area(megawes)
    assert float(b) == pytest.approx(2 * le[-1, 1], rel=1e-13)
    dy = np.diff(le[:, 1])
    S_hand = 2 * np.sum(dy * (c[:-1] + c[1:]) / 2)
    assert float(S) == pytest.approx(S_hand, rel=1e-3)
    # Tail volume S_t l_t / (S_ref c_ref): the HT is a 7.6 m x 2.8 m rectangle at x = 12 m
    # (its aerodynamic centre at its quarter chord, pitched by its incidence); the wing's
    # quarter-chord line (LE + c cos(twist)/4, sections linear in y) averaged over its area.
    ht = megawes.params["ht"]
    S_t = float(ht["span"]) * float(ht["root_chord"])
    x_t = float(ht["origin"][0]) + 0.25 * float(ht["root_chord"]) * np.cos(float(ht["incidence"]))
    y = np.linspace(0.0, le[-1, 1], 400001)
    cy, xy, ty = (np.interp(y, le[:, 1], q) for q in (c, le[:, 0], th))
    x_w = np.trapezoid(cy * (xy + 0.25 * cy * np.cos(ty)), y) / np.trapezoid(cy, y)
    ref = megawes.reference
    tv_hand = S_t * (x_t - x_w) / (float(ref["area"]) * float(ref["chord"]))
    assert float(tail_volume(megawes)) == pytest.approx(tv_hand, rel=1e-5)  # the wing's discrete centroid


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(variables="wing.nothing"), "variables"),
        (dict(variables="pitch,pitch"), "variables"),
        (dict(variables="pitch", constraints=["tension>=design"]), "constraint tension"),
        (dict(variables="pitch", constraints=["lift<=3"]), "constraint"),
        (dict(variables="pitch", bounds={"pitch": (0.5, 0.2)}), "bounds.pitch"),
        (dict(variables="pitch", bounds={"reel_out": (0, 1)}), "bounds"),
        (dict(variables="pitch", objective="lift"), "objective"),
    ],
)
def test_bad_input_names_the_field(megawes, kw, field):
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=3.0)
    with pytest.raises(awevsm.InputError) as e:
        optimise(megawes, c, **kw)
    assert e.value.field == field


# ---------------------------------------------------------------------------- slow


def _central(d, z, i, h):
    e = np.zeros_like(z)
    e[i] = h
    vp, vm = (d.evaluate(z + s * e)[0] for s in (1.0, -1.0))
    return (vp - vm) / (2 * h)


@pytest.mark.slow
def test_gradients_through_the_trim_equal_central_differences(megawes):
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=WIND / 3)
    names = STUDY_VARIABLES
    d = setup(megawes, c, names, STUDY_CONSTRAINTS)
    vals, J, _, _ = d.evaluate(d.z0)
    n_compiled = program.compiled_count()
    for i in range(len(d.z0)):
        # A small step: the trims' strong curvature in the attachment and the pitch (the
        # stability rows' second derivative is ~1e3 per rad²) needs it; the values are
        # Newton-corrected to the exact roots, so the step's rounding stays ~1e-10.
        h = 2e-5 * (d.hi[i] - d.lo[i])
        fd = _central(d, d.z0, i, h)
        scale = np.maximum(np.abs(J).max(axis=1), 1e-300)  # each row's size
        err = np.abs(fd - J[:, i]) / scale
        assert err.max() <= 1e-6, (names.split(",")[i], err.max(), int(np.argmax(err)))
    assert program.compiled_count() == n_compiled  # no recompilation per point


@pytest.mark.slow
def test_reel_out_optimum_is_loyds_and_power_below_loyds_bound(megawes):
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=3.0)
    r = optimise(megawes, c, variables=["reel_out"], constraints=["tension<=design"], mass=None)
    assert r.status.converged, r.status
    f = r.variables["reel_out"] / WIND
    # Loyd: v_r/W = 1/3 without tether drag; the trim's wind through the circle is
    # W − v_r cos κ (the reel-out along the line, at the cone angle): 1/(3 cos κ).
    assert abs(f - 1 / 3) <= 0.05 / 3
    kappa = np.arcsin(float(r.trim.R0) / (float(c.tether.length) * (1 + float(r.trim.eps_t))))
    assert abs(f - 1 / (3 * np.cos(kappa))) <= 0.02 / 3
    assert r.objective < r.loyd_bound
    assert r.kkt["stationarity"] <= 1e-6


@pytest.mark.slow
def test_pitch_optimum_is_where_the_scanned_power_peaks(megawes):
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=4.0)
    r = optimise(megawes, c, variables=["pitch"], constraints=["tension<=design"], mass=None)
    assert r.status.converged, r.status
    th = r.variables["pitch"]
    assert r.bounds["pitch"][0] < th < r.bounds["pitch"][1]  # an interior optimum: dP/dθ = 0
    kite = r.kite
    grid = th + np.radians(np.arange(-0.5, 0.5001, 0.05))
    P, x = [], r.trim.x
    for t in grid:
        q = awevsm.trim(kite, c.replace(pitch=t), guess=x)
        assert q.converged
        x = q.x
        P.append(float(c.tether.EA) * float(q.eps_t) * float(c.reel_out))
    P = np.asarray(P)
    k = int(np.argmax(P))
    assert 0 < k < len(P) - 1
    a, b, _ = np.polyfit(grid[k - 1 : k + 2] - th, P[k - 1 : k + 2], 2)
    assert abs(-b / (2 * a)) <= np.radians(0.01)  # the scan's parabola peaks at the optimum
    assert r.objective >= P.max() * (1 - 1e-9)


@pytest.mark.slow
def test_kkt_at_a_constrained_optimum(megawes):
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=WIND / 3)
    b = float(variable_value(megawes, c, parse_variables(megawes, "wing.span")[0]))
    ch = float(megawes.params["wing"]["chord"][0])
    bounds = {"wing.span": (0.7 * b, 1.6 * b), "wing.chord": (0.7 * ch, 1.6 * ch)}  # room to grow
    r = optimise(megawes, c, variables=STUDY_VARIABLES, bounds=bounds, constraints=STUDY_CONSTRAINTS)
    assert r.status.converged, r.status
    assert r.kkt["stationarity"] <= 1e-6
    assert r.kkt["feasibility"] <= 1e-6
    assert r.kkt["complementarity"] <= 1e-6
    active = [n for n, q in r.constraints.items() if q["active"]]
    assert active, r.constraints  # the span's room makes a constraint bind
    assert all(q["multiplier"] >= 0 for q in r.constraints.values())
    assert r.objective > r.objective_start
    assert r.objective < r.loyd_bound
    assert [h for h in r.history if "objective" in h]


@pytest.mark.slow
def test_cli_writes_a_kite_that_loads_and_trims(tmp_path, capsys):
    # In process, the reel-out test's design structure: its compiled program serves.
    out = tmp_path / "best.toml"
    argv = ["optimise", "megawes", "--vary", "reel_out", "--wind", str(WIND), "--reel-out", "3",
            "--constraint", "tension<=design", "--no-mass-model", "--out", str(out), "--json"]  # fmt: skip
    code = cli.main(argv)
    stdout, stderr = capsys.readouterr()
    assert code == 0, stderr
    doc = json.loads(stdout)
    assert set(doc) == {
        "variables",
        "start",
        "objective",
        "objective_start",
        "loyd_bound",
        "constraints",
        "status",
        "seconds",
    }
    assert set(doc["constraints"]["tension"]) == {"value", "bound", "multiplier", "active"}
    assert doc["status"]["converged"] and doc["objective"] < doc["loyd_bound"]
    kite = awevsm.load_kite(out)
    c = awevsm.TrimConditions.create(kite, wind=WIND)
    assert float(c.reel_out) == pytest.approx(doc["variables"]["reel_out"])
    r = awevsm.trim(kite, c)
    assert r.converged
    assert float(c.tether.EA) * float(r.eps_t) * float(c.reel_out) == pytest.approx(
        doc["objective"], rel=1e-8
    )


@pytest.mark.slow
def test_gravity_form_mean_power_gradients_and_optimum():
    # The gravity form trims the design at several azimuths and averages the power; a
    # kite light enough for 12 m/s on the whole circle (megawes has no quasi-steady trim
    # on the rising side there: docs/design.md §9).
    kite = awevsm.load_kite("zefiro-class")
    opts = awevsm.TrimOptions(gravity=True)
    c = awevsm.TrimConditions.create(kite, wind=WIND, reel_out=3.0)
    cons = ["tension<=design", "stall>=2", "controls<=1"]
    d = setup(kite, c, "pitch,reel_out", cons, options=opts, azimuths=3)
    vals, J, aux, trims = d.evaluate(d.z0)
    powers = [float(c.tether.EA) * float(t.eps_t) * float(c.reel_out) for t in trims]
    assert vals[0] == pytest.approx(np.mean(powers), rel=1e-9)  # the mean over the circle
    assert len({round(p, 3) for p in powers}) == 3  # gravity makes the azimuths differ
    scale = np.maximum(np.abs(J).max(axis=1), 1e-300)
    for i in range(2):
        fd = _central(d, d.z0, i, 2e-5 * (d.hi[i] - d.lo[i]))
        assert (np.abs(fd - J[:, i]) / scale).max() <= 1e-6
    # Above about 7° of pitch the trim stops existing at some azimuth (the search then
    # crawls along that edge, which no constraint describes): the pitch is bounded below it.
    r = optimise(kite, c, variables="pitch,reel_out", constraints=cons, options=opts, azimuths=3,
                 bounds={"pitch": (-0.17, 0.10)})  # fmt: skip
    assert r.status.converged, r.status
    assert r.kkt["stationarity"] <= 1e-6
    # Loyd's reel-out with the wind through the tilted circle, W cos β_e / 3.
    assert r.variables["reel_out"] == pytest.approx(WIND * np.cos(float(c.elevation)) / 3, rel=0.05)
    assert r.objective > r.objective_start
    assert r.objective < r.loyd_bound
    assert len(r.trims) == 3


@pytest.mark.slow
def test_failed_trims_are_backtracked_and_recorded(megawes, monkeypatch):
    # Designs beyond v_r = 3.8 m/s made not to trim (the free optimum is above it): the
    # search must not stop at them, must record them, and ends at a design that trims.
    Design = sys.modules["awevsm.design.optimise"].Design
    trims = Design.trims

    def failing(self, z, X=None):
        return None if z[0] > 3.8 else trims(self, z, X)

    monkeypatch.setattr(Design, "trims", failing)
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=3.0)
    r = optimise(megawes, c, variables=["reel_out"], constraints=["tension<=design"], mass=None, max_iter=30)
    failed = [h for h in r.history if h.get("failed_trim")]
    assert failed and all(h["z"]["reel_out"] > 3.8 for h in failed)
    assert 3.0 < r.variables["reel_out"] <= 3.8
    assert r.objective > r.objective_start
    assert all(t.converged for t in r.trims)


@pytest.mark.slow
def test_aspect_ratio_bound_binds_at_the_optimum(megawes):
    # The span alone: more span, more power (to its upper bound without this constraint).
    # At fixed chords the area scales with the span (every panel's width by b/b0), so
    # A = b²/S = A0 b/b0: the bound A ≤ 1.1 A0 holds the span at 1.1 b0 exactly.
    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=WIND / 3)
    from awevsm.design.functions import first_span_area

    b0, S0 = (float(q) for q in first_span_area(megawes))
    A0 = b0**2 / S0
    bound = 1.1 * A0
    r = optimise(
        megawes, c, variables=["wing.span"], constraints=["tension<=design", f"aspect_ratio<={bound}"]
    )
    assert r.status.converged, r.status
    q = r.constraints["aspect_ratio"]
    assert q["active"] and q["multiplier"] > 0 and not r.constraints["tension"]["active"]
    assert q["value"] == pytest.approx(bound, rel=1e-9)
    b = r.variables["wing.span"]
    assert b == pytest.approx(1.1 * b0, rel=1e-9)
    assert float(np.asarray(r.kite.params["wing"]["leading_edge"])[-1, 1]) * 2 == pytest.approx(b, rel=1e-12)
    assert r.kkt["stationarity"] <= 1e-6 and r.kkt["feasibility"] <= 1e-6 and r.kkt["complementarity"] <= 1e-6
    # The multiplier is the power's price of the bound: dP*/dA = dP/db · db/dA = dP/db · b0/A0,
    # dP/db by central differences of re-solved trims at the optimum.
    d = setup(megawes, c, ["wing.span"], ["tension<=design", f"aspect_ratio<={bound}"])
    h = 1e-4 * b
    fd = (d.evaluate(np.array([b + h]))[0][0] - d.evaluate(np.array([b - h]))[0][0]) / (2 * h)
    assert q["per_unit"] == pytest.approx(fd * b0 / A0, rel=1e-5)


@pytest.mark.slow
def test_closed_loop_constraint_gradient_and_binding_optimum(megawes):
    # closed_loop: the LQR closed loop's largest real part at the design's v_r = 0 trim
    # (the Riccati solution by SciPy with its implicit-function derivative, the eigenvalues
    # by LAPACK). The pitch alone: the power peaks near 0.2° (closed loop about −0.146 /s
    # there), and between the set-points −1.7° and 1.1° the closed loop's largest real part
    # (one real mode) falls smoothly with the pitch (about −0.138 to −0.154 /s), so a bound
    # of −0.150 /s holds the pitch above the free optimum, near 0.6°. (Outside that range
    # megawes' linear model jumps: at 1.115°, ∂u̇/∂θ of A by 24.5 m/s² per rad between
    # 0.01° steps, and so does the closed loop, from −0.154 to −0.175 /s.)
    from awevsm.design.stability import closed_loop_abscissa
    from awevsm.flight.control import lqr
    from awevsm.flight.dynamics import linear_stability

    c = awevsm.TrimConditions.create(megawes, wind=WIND, reel_out=4.0)
    cons = ["tension<=design", "closed_loop<=-0.15"]
    d = setup(megawes, c, ["pitch"], cons, mass=None)
    vals, J, aux, _ = d.evaluate(d.z0)
    # Its value against awevsm.lqr with the same weights on the same linear model.
    kd, cd = d.point(d.z0)
    c_lin = cd.replace(reel_out=0.0)
    t_lin = awevsm.trim(kd, c_lin, guess=d.X[-1])
    model = linear_stability(kd, c_lin, t_lin)
    n = len(model.states)
    w = d.data["weights"]
    Q, R = np.diag(w[:n]), np.diag(w[n:])
    ref = float(np.max(np.real(lqr(model, Q, R).closed_loop.eigenvalues)))
    assert float(aux["closed_loop"]) == pytest.approx(ref, rel=1e-9)
    assert float(closed_loop_abscissa(model.A, model.B, Q, R)) == pytest.approx(ref, rel=1e-12)
    # Its gradient through both trims (the reel-out one and the v_r = 0 one) against central
    # differences of re-solved trims.
    fd = _central(d, d.z0, 0, 2e-5 * (d.hi[0] - d.lo[0]))
    scale = np.maximum(np.abs(J).max(axis=1), 1e-300)
    assert (np.abs(fd - J[:, 0]) / scale).max() <= 1e-6
    # The search with the bound active.
    r = optimise(megawes, c, variables=["pitch"], constraints=cons, mass=None)
    assert r.status.converged, r.status
    q = r.constraints["closed_loop"]
    assert q["active"] and q["multiplier"] > 0
    assert q["value"] == pytest.approx(-0.15, abs=1e-7)
    assert r.kkt["stationarity"] <= 1e-6 and r.kkt["feasibility"] <= 1e-6 and r.kkt["complementarity"] <= 1e-6
    # Active, not merely touching: past the power's peak, the power falls with the pitch
    # there, and the bound keeps the pitch from coming back (the closed loop rises).
    v_opt, J_opt, _, _ = d.evaluate(np.array([r.variables["pitch"]]))
    assert J_opt[0, 0] < 0 and J_opt[2, 0] < 0  # dP/dθ < 0, d(closed loop)/dθ < 0
    assert r.variables["pitch"] > r.start["pitch"]
