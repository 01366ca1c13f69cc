"""awevsm.simulate (issue 32): each check against something independent of the simulator.

Fast: the trim is an equilibrium of the simulator's equations; their Jacobian, carried
to the rotating frame, is linear_stability's A (and free flight's, linear_free_flight's);
a pendulum without aerodynamics conserves energy; RK4's error falls as dt⁴. Slow: modes
in time, power at constant reel-out, a gradient through a run, the closed loop after a
wind step, the dynamic tether's catenary and quasi-static limit.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import awevsm
from awevsm.flight.free_dynamics import linear_free_flight
from awevsm.flight.rigid_body import dcm_euler, euler_dcm, quaternion_dcm
from awevsm.simulation import setup, simulate
from awevsm.simulation.model import evaluate, from_rotating_state, rotating_rhs, rotating_state
from awevsm.simulation.simulate import run_program

BODY = awevsm.SolverOptions(wake="body")


@pytest.fixture(scope="module")
def circle():
    """megawes on its circle (the thesis' form), without the straight line's drag: the
    tether model of linear_stability (its line turns at the trim's Ω whatever the
    motion), so that the two Jacobians are the same function's."""
    kite = awevsm.load_kite("megawes")
    cond = awevsm.TrimConditions.create(kite)
    opts = awevsm.TrimOptions(tether_drag=False, solver=BODY)
    tr = awevsm.trim(kite, cond, opts)
    assert bool(tr.converged)
    return kite, cond, opts, tr, awevsm.linear_stability(kite, cond, tr, opts)


@pytest.fixture(scope="module")
def coarse_circle():
    """The circle of ``circle`` on a coarser megawes (28 panels): the fast suite's."""
    kite = awevsm.load_kite("megawes").with_panels((16, 8, 4))
    cond = awevsm.TrimConditions.create(kite)
    opts = awevsm.TrimOptions(tether_drag=False, solver=BODY)
    tr = awevsm.trim(kite, cond, opts)
    assert bool(tr.converged)
    return kite, cond, opts, tr


def test_trim_is_equilibrium(coarse_circle):
    kite, cond, opts, tr = coarse_circle
    cfg, P, y0, carry0, _ = setup(kite, tr, conditions=cond, trim_options=opts, controller=None)
    # The start is the trim's state: the rotating-frame deviation is zero.
    assert np.max(np.abs(rotating_state(y0, 0.0, P["frame"]))) < 1e-9
    f = jax.jit(lambda s: rotating_rhs(cfg, P, s, carry0))
    s0 = jnp.zeros(12)
    sdot = np.asarray(f(s0))
    U0, R0 = float(tr.x[0]), float(tr.x[1])
    acc = U0**2 / R0  # the centripetal acceleration of the circle
    assert np.max(np.abs(sdot[3:6])) / acc < 1e-8
    assert np.max(np.abs(sdot[9:12])) < 1e-8 * (U0 / R0) ** 2 * 100


@pytest.mark.slow
def test_jacobian_is_linear_stability(circle):
    """The simulator's ∂f/∂s carried to the rotating frame is linear_stability's A to
    1e-8 per column (measured: ~1e-15)."""
    kite, cond, opts, tr, lin = circle
    cfg, P, y0, carry0, _ = setup(kite, tr, conditions=cond, trim_options=opts, controller=None)
    s0 = jnp.zeros(12)
    A = np.asarray(jax.jit(jax.jacfwd(lambda s: rotating_rhs(cfg, P, s, carry0)))(s0))
    scale = np.maximum(np.abs(lin.A).max(0), 1e-300)
    assert np.all(np.abs(A - lin.A).max(0) / scale < 1e-8)


def test_rotating_map_roundtrip(coarse_circle):
    kite, cond, opts, tr = coarse_circle
    _, P, _, _, _ = setup(kite, tr, conditions=cond, trim_options=opts, controller=None)
    s = jnp.asarray(np.random.default_rng(0).normal(size=12) * 0.05)
    back = rotating_state(from_rotating_state(s, P["frame"]), 0.0, P["frame"])
    assert np.max(np.abs(np.asarray(back) - np.asarray(s))) < 1e-12


_NED = np.array([1.0, -1.0, -1.0])


def _free_to_y(s, alt):
    C_GB = _NED[:, None] * euler_dcm(s[6], s[7], s[8])
    from awevsm.flight.rigid_body import dcm_quaternion

    pos = jnp.stack([s[9], -s[10], alt - s[11]])
    return jnp.concatenate([pos, C_GB @ s[0:3], dcm_quaternion(C_GB), s[3:6]])


def _y_to_free(y, alt):
    C_GB = quaternion_dcm(y[6:10] / jnp.linalg.norm(y[6:10]))
    ang = dcm_euler(_NED[:, None] * C_GB)
    return jnp.concatenate([C_GB.T @ y[3:6], y[10:13], ang, jnp.stack([y[0], -y[1], alt - y[2]])])


@pytest.mark.slow
def test_free_flight_jacobian_is_linear_free_flight():
    kite = awevsm.load_kite("zefiro-class")
    tr = awevsm.flight_trim(kite, 25.0)
    lin = linear_free_flight(kite, tr)
    alt = 1000.0
    cfg, P, y0, carry0, _ = setup(kite, tr, controller=None, solver=awevsm.SolverOptions(), altitude=alt)
    s_trim = np.asarray(_y_to_free(y0, alt))

    def sdot(s):
        y = _free_to_y(s, alt)
        ydot = evaluate(cfg, P, 0.0, y, carry0)[0]
        return jax.jvp(lambda y: _y_to_free(y, alt), (y,), (ydot,))[1]

    f0 = np.asarray(jax.jit(sdot)(jnp.asarray(s_trim)))
    # The steady glide or climb: no acceleration, the translation only.
    assert np.max(np.abs(f0[0:9])) < 1e-8 * float(tr.airspeed)
    A = np.asarray(jax.jit(jax.jacfwd(sdot))(jnp.asarray(s_trim)))
    scale = np.maximum(np.abs(lin.A).max(0), 1e-12)
    assert np.all(np.abs(A - lin.A).max(0) / scale < 1e-8)


# ------------------------------------------------------------- pendulum, RK4 order


def _pendulum(dt, duration=6.0):
    """megawes with no aerodynamics hanging on its massless, drag-free simple tether
    (EA: a stiff spring), released at rest 45° from the vertical, the line 0.1 %
    stretched. Gravity points up (g < 0 in the start), so that the kite hangs above the
    ground station and the ground never comes into play."""
    from awevsm.simulation.start import from_state

    kite = awevsm.load_kite("megawes")
    L = float(kite.params["tether"]["length"])
    el = np.deg2rad(45.0)
    q = awevsm.flight.rigid_body.dcm_quaternion(np.eye(3) * _NED[:, None], xp=np)
    mp = awevsm.flight.problem.mass_properties(kite)
    r_att = np.array([-1.0, 1.0, -1.0]) * (np.asarray(mp["attachment"]) - np.asarray(mp["cg"]))
    C = np.asarray(quaternion_dcm(jnp.asarray(q)))
    p_att = L * 1.001 * np.array([np.cos(el), 0.0, np.sin(el)])
    start = dict(position=p_att - C @ r_att, velocity=np.zeros(3), quaternion=q, rates=np.zeros(3))
    st = from_state(kite, start, wind=0.0, g=-9.80665)
    st = dataclasses.replace(st, tether_drag=False)
    return simulate(kite, st, duration, dt=dt, aero="none", tether="simple", controller=None), kite


def _energy(traj, kite):
    mp = awevsm.flight.problem.mass_properties(kite)
    m, inertia = float(mp["mass"]), np.asarray(mp["inertia"])
    line = awevsm.TrimConditions.create(kite).tether
    EA, L = float(line.EA), float(line.length)
    r_att = np.array([-1.0, 1.0, -1.0]) * (np.asarray(mp["attachment"]) - np.asarray(mp["cg"]))
    C = np.stack([np.asarray(quaternion_dcm(q, xp=np)) for q in traj.quaternion])
    p_att = traj.position + np.einsum("nij,j->ni", C, r_att)
    stretch = np.linalg.norm(p_att, axis=1) - L
    kin = 0.5 * m * np.sum(traj.velocity**2, 1) + 0.5 * np.einsum(
        "ni,ij,nj->n", traj.rates, inertia, traj.rates
    )
    return kin - m * 9.80665 * traj.position[:, 2] + 0.5 * EA / L * stretch**2


def test_pendulum_conserves_energy_and_rk4_is_fourth_order():
    traj, kite = _pendulum(0.005)
    assert traj.status.ok
    E = _energy(traj, kite)
    swing = np.ptp(0.5 * float(kite.params["mass"]["mass"]) * np.sum(traj.velocity**2, 1))
    assert swing > 1e5  # it swings
    assert np.max(np.abs(E - E[0])) / swing < 1e-6
    # Order: the end state at dt, dt/2 against dt/8.
    ref, _ = _pendulum(0.005 / 8, duration=2.0)
    errs = []
    for dt in (0.02, 0.01):
        tr, _ = _pendulum(dt, duration=2.0)
        errs.append(np.linalg.norm(tr.position[-1] - ref.position[-1]))
    assert 13.0 < errs[0] / errs[1] < 19.0  # 2⁴ = 16


# ------------------------------------------------------------------------ slow


@pytest.mark.slow
def test_modes_in_time(circle):
    """A small eigenvector perturbation grows or decays as e^{λt}: the fitted rate within
    1 % of the eigenvalue, for a real mode and for an oscillatory one."""
    kite, cond, opts, tr, lin = circle
    lam, vec = np.linalg.eig(lin.A)
    cfg, P, y0, carry0, _ = setup(kite, tr, conditions=cond, trim_options=opts, controller=None)
    checked = set()
    for kind in ("real", "complex"):
        cand = [
            i
            for i in range(12)
            if (abs(lam[i].imag) > 1e-3) == (kind == "complex") and abs(lam[i].real) > 0.05
        ]
        i = max(cand, key=lambda i: lam[i].real)
        v = np.real(vec[:, i])
        v = v / np.max(np.abs(v)) * 1e-4
        T = min(3.0, 2.0 / abs(lam[i].real))
        dt = 0.005
        n = int(round(T / dt))
        y_start = from_rotating_state(jnp.asarray(v), P["frame"])
        out = jax.jit(run_program, static_argnames=("cfg", "n_save", "every", "method"))(
            cfg, P, y_start, carry0, dt, n_save=n + 1, every=1
        )
        s = np.asarray(jax.vmap(lambda y, t: rotating_state(y, t, P["frame"]))(out["y"], out["t"]))
        t = np.asarray(out["t"])
        # Project on the mode: the left eigenvector's coefficient.
        w = np.linalg.inv(vec)[i]
        c = s @ w
        c0 = c[0]
        ratio = c / c0
        k = len(t) // 2
        if kind == "real":
            fit = np.polyfit(t[k:], np.log(np.abs(ratio[k:])), 1)[0]
            assert abs(fit - lam[i].real) < 0.01 * abs(lam[i])
        else:
            lr = np.log(ratio)
            fit_re = np.polyfit(t[k:], np.real(lr[k:]), 1)[0]
            fit_im = np.polyfit(t[k:], np.unwrap(np.imag(lr))[k:], 1)[0]
            assert abs(fit_re - lam[i].real) < 0.01 * abs(lam[i])
            assert abs(fit_im - lam[i].imag) < 0.01 * abs(lam[i])
        checked.add(kind)
    assert checked == {"real", "complex"}


@pytest.mark.slow
def test_reel_out_power_matches_trim():
    """Mean T·v_r over a lap against the trim's traction power (the thesis' form). At
    v_r = 1 m/s the line grows 1.4 % over the lap; the quasi-steady trim neglects that
    and the Coriolis force (measured: -1.2 % at 1 m/s, -4.1 % at 4 m/s, where the line
    grows 7 %; docs/simulation.md)."""
    kite = awevsm.load_kite("megawes")
    vr = 1.0
    cond = awevsm.TrimConditions.create(kite, reel_out=vr)
    opts = awevsm.TrimOptions(solver=BODY)
    tr = awevsm.trim(kite, cond, opts)
    assert bool(tr.converged)
    lap = 2 * np.pi / float(tr.omega)
    traj = simulate(kite, tr, lap, dt=0.02, conditions=cond, trim_options=opts, winch=vr)
    assert traj.status.ok
    p_trim = float(tr.tether_tension) * vr
    p_sim = float(np.mean(traj.power))
    assert abs(p_sim - p_trim) / p_trim < 0.02


@pytest.mark.slow
def test_gradient_of_mean_power_against_central_differences():
    kite = awevsm.load_kite("megawes")
    vr = 4.0
    cond = awevsm.TrimConditions.create(kite, reel_out=vr)
    opts = awevsm.TrimOptions(solver=BODY)
    tr = awevsm.trim(kite, cond, opts)
    cfg, P, y0, carry0, _ = setup(kite, tr, conditions=cond, trim_options=opts, winch=vr)

    def mean_power(W):
        P2 = dict(P, wind=dict(P["wind"], W=W))
        out = run_program(cfg, P2, y0, carry0, 0.02, n_save=26, every=1)
        return jnp.mean(out["diag"]["power"])

    W0 = float(P["wind"]["W"])
    vg = jax.jit(jax.value_and_grad(mean_power))  # one program for the values too
    g = float(vg(W0)[1])
    h = 1e-3
    fd = (float(vg(W0 + h)[0]) - float(vg(W0 - h)[0])) / (2 * h)
    assert abs(g - fd) / abs(fd) < 1e-5


@pytest.mark.slow
def test_closed_loop_recovers_from_wind_step():
    kite = awevsm.load_kite("megawes")
    cond = awevsm.TrimConditions.create(kite)
    opts = awevsm.TrimOptions(solver=BODY)
    tr = awevsm.trim(kite, cond, opts)
    traj = simulate(kite, tr, 30.0, dt=0.02, conditions=cond, trim_options=opts, step=dict(t=1.0, dW=2.0),
                    save_every=5)  # fmt: skip
    assert traj.status.ok
    cfg, P, _, _, _ = setup(kite, tr, conditions=cond, trim_options=opts)
    y = np.column_stack([traj.position, traj.velocity, traj.quaternion, traj.rates])
    s = np.asarray(
        jax.vmap(lambda y, t: rotating_state(y, t, P["frame"]))(jnp.asarray(y), jnp.asarray(traj.t))
    )
    dev = np.linalg.norm(s[:, 0:3], axis=1)
    # After the step the kite settles on a nearby circle: its deviation stops changing.
    late = dev[traj.t > 20.0]
    assert np.ptp(late) < 0.1 * max(np.max(dev), 1.0)
    assert np.max(traj.tension) < 1.5 * float(tr.tether_tension)


def test_trajectory_save_roundtrip(tmp_path):
    traj, _ = _pendulum(0.02, duration=0.2)
    p = traj.save(tmp_path / "run.npz")
    z = np.load(p)
    assert np.array_equal(z["position"], traj.position)
    c = traj.save(tmp_path / "run.csv")
    data = np.loadtxt(c, delimiter=",", comments="#", skiprows=2)
    assert np.allclose(data[:, 0], traj.t, rtol=0, atol=0)


# ------------------------------------------------------------------ dynamic tether


def _hanging(n=15):
    """The dynamic tether's rest shape between the ground station and a fixed end
    point, under gravity, no wind: the roots of its particles' accelerations."""
    from awevsm.simulation.model import Config, dynamic_tether

    kite = awevsm.load_kite("megawes")
    line = awevsm.TrimConditions.create(kite).tether
    L0 = float(line.length)
    end = 0.95 * L0 * np.array([np.cos(np.radians(30.0)), 0.0, np.sin(np.radians(30.0))])
    cfg = Config(tether="dynamic", particles=n, wind="uniform")
    wind = {k: jnp.asarray(v) for k, v in dict(W=0.0, z_ref=100.0, z0=0.1, exponent=0.1, step=0.0, t_step=1e30,
                                               gust=0.0, t_gust=1e30, T_gust=1.0).items()}  # fmt: skip
    P = dict(line=line, L=line.length, rho=jnp.asarray(1.225), g=jnp.asarray([0.0, 0.0, -9.80665]), wind=wind,
             tether_damping=jnp.asarray(0.0))  # fmt: skip
    acc = jax.jit(lambda X: dynamic_tether(P, cfg, 0.0, jnp.asarray(end), jnp.zeros(3), X.reshape(n, 3),
                                           jnp.zeros((n, 3)))[0].reshape(-1))  # fmt: skip
    # Started 1e-4 off the quasi-static tether's rest shape (a straight start is slack,
    # and so is the continuous catenary's, whose chords are shorter than its arcs).
    from awevsm.flight.tether import lumped_tether

    qs = lumped_tether(end, line, gravity=np.array([0.0, 0.0, -9.80665]))
    X0 = (np.asarray(qs.positions[-2:0:-1]) * (1 + 1e-4)).reshape(-1)  # ground to kite
    jac = jax.jit(jax.jacfwd(acc))
    x = jnp.asarray(X0)
    for _ in range(30):  # Newton on the accelerations
        a = acc(x)
        if float(jnp.max(jnp.abs(a))) < 1e-10:
            break
        x = x + jnp.linalg.solve(jac(x), -a)
    X = np.asarray(x).reshape(n, 3)
    _, f_kite, t_ground = dynamic_tether(
        P, cfg, 0.0, jnp.asarray(end), jnp.zeros(3), jnp.asarray(X), jnp.zeros((n, 3))
    )
    return line, end, X, np.asarray(f_kite), np.asarray(t_ground), float(np.max(np.abs(acc(jnp.asarray(X)))))


def _elastic_catenary(line, end):
    """Irvine's elastic catenary (Cable Structures, 1981, §2.2) through the ground
    station and ``end`` (x, z): the horizontal tension H, the vertical tension V0 at
    the ground, and the shape (x, z) at the unstretched arc length s."""
    from scipy.optimize import fsolve

    EA, L0 = float(line.EA), float(line.length)
    w = float(line.mass_per_length) * 9.80665
    x1, z1 = float(np.hypot(end[0], end[1])), float(end[2])

    def shape(s, H, V0):
        x = H * s / EA + H / w * (np.arcsinh((V0 + w * s) / H) - np.arcsinh(V0 / H))
        z = w * s**2 / (2 * EA) + V0 * s / EA + H / w * (np.hypot(1, (V0 + w * s) / H) - np.hypot(1, V0 / H))
        return x, z

    H, V0 = fsolve(lambda p: np.subtract(shape(L0, *p), (x1, z1)), [w * L0, 0.0], xtol=1e-13)
    return H, V0, shape


@pytest.mark.slow
def test_dynamic_tether_hangs_in_the_catenary_and_is_the_quasi_static_tether_at_rest():
    from awevsm.flight.tether import lumped_tether

    n = 15
    line, end, X, f_kite, t_ground, res = _hanging(n)
    assert res < 1e-8
    H, V0, shape = _elastic_catenary(line, end)
    s = np.arange(1, n + 1) / (n + 1) * float(line.length)
    xc, zc = shape(s, H, V0)
    sag = np.max(np.abs(zc - s / float(line.length) * end[2]))  # below the chord
    # Ground tension and the shape within 1 % of the continuous catenary.
    assert abs(np.linalg.norm(t_ground) - np.hypot(H, V0)) / np.hypot(H, V0) < 0.01
    dev = np.hypot(np.hypot(X[:, 0], X[:, 1]) - xc, X[:, 2] - zc)
    assert np.max(dev) / float(line.length) < 0.01
    assert sag > 0.02 * float(line.length)  # a real sag, not a straight line
    # The quasi-static lumped tether with no rotation and no wind: the same line at rest.
    qs = lumped_tether(end, line, gravity=np.array([0.0, 0.0, -9.80665]))
    assert np.allclose(np.asarray(qs.ground_tension), t_ground, rtol=1e-8, atol=1e-6)
    assert np.allclose(np.asarray(qs.force), f_kite, rtol=1e-8, atol=1e-6)
    assert np.allclose(np.asarray(qs.positions[-2:0:-1]), X, rtol=0, atol=1e-6)


# ------------------------------------------------------------------- events, CLI


def test_ground_contact_ends_the_run():
    """A kite dropped from 20 m without aerodynamics and tether falls freely: the run
    ends at the ground at t = √(2h/g), with its reason."""
    kite = awevsm.load_kite("megawes")
    q = awevsm.flight.rigid_body.dcm_quaternion(np.eye(3) * _NED[:, None], xp=np)
    start = dict(position=[0.0, 0.0, 20.0], velocity=np.zeros(3), quaternion=q, rates=np.zeros(3))
    traj = simulate(kite, start, 5.0, dt=0.01, aero="none", tether="none", controller=None)
    assert not traj.status.ok and traj.status.reason == "ground_contact"
    assert abs(traj.status.t_end - np.sqrt(2 * 20.0 / 9.80665)) < 0.011
    assert traj.position[-1, 2] >= 0.0


def test_cli_bad_input_is_exit_2(capsys):
    from awevsm.cli.app import main

    assert main(["simulate", "megawes", "--dt", "0"]) == 2
    assert "--dt" in capsys.readouterr().err
    assert main(["simulate", "megawes", "--gust", "1:2"]) == 2


@pytest.mark.slow
def test_cli_run_ended_early_is_exit_3(capsys, tmp_path):
    from awevsm.cli.app import main

    out = tmp_path / "glide.csv"
    code = main(
        ["simulate", "megawes", "--tether", "none", "--altitude", "30", "--duration", "20", "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 3 and "touched the ground" in err
    data = np.loadtxt(out, delimiter=",", comments="#", skiprows=2)
    assert data[-1, 3] >= 0.0 and data[0, 3] == 30.0  # position_z


@pytest.mark.slow
def test_adaptive_tsit5_meets_its_tolerance_and_diffrax_rk4_is_the_scan():
    """The pendulum: diffrax's Tsit5 with a PID controller at rtol = atol = 1e-8 against
    the scan's RK4 at dt/8 (an error well below the tolerance's scale), and diffrax's RK4
    at the scan's step gives the scan's numbers."""
    from awevsm.simulation.start import from_state

    kite = awevsm.load_kite("megawes")
    L = float(kite.params["tether"]["length"])
    q = awevsm.flight.rigid_body.dcm_quaternion(np.eye(3) * _NED[:, None], xp=np)
    mp = awevsm.flight.problem.mass_properties(kite)
    r_att = np.array([-1.0, 1.0, -1.0]) * (np.asarray(mp["attachment"]) - np.asarray(mp["cg"]))
    C = np.asarray(quaternion_dcm(jnp.asarray(q)))
    p_att = L * 1.001 * np.array([np.cos(0.7), 0.0, np.sin(0.7)])
    start = dict(position=p_att - C @ r_att, velocity=np.zeros(3), quaternion=q, rates=np.zeros(3))
    st = dataclasses.replace(from_state(kite, start, wind=0.0, g=-9.80665), tether_drag=False)
    kw = dict(aero="none", tether="simple", controller=None)
    ref = simulate(kite, st, 2.0, dt=0.01 / 8, save_every=8, **kw)
    rk4 = simulate(kite, st, 2.0, dt=0.01, **kw)
    drk4 = simulate(kite, st, 2.0, dt=0.01, method="diffrax-rk4", **kw)
    assert np.max(np.abs(drk4.position - rk4.position)) < 1e-9 * L
    ad = simulate(kite, st, 2.0, dt=0.01, method="tsit5", rtol=1e-8, atol=1e-8, **kw)
    err = np.max(np.abs(ad.position - ref.position[::1][: len(ad.t)]))
    assert err < 1e-8 * L * 100


def test_lut_loads_invert_the_coefficients():
    """The table's force and moment from CL, CD, CY, Cl, Cm, Cn are those the VSM's
    coefficient map (awevsm.vsm.loads.coefficients) made them from."""
    from awevsm.simulation.lut import lut_loads
    from awevsm.vsm.loads import coefficients

    F, M = jnp.array([-300.0, 120.0, 4000.0]), jnp.array([10.0, -20.0, 5.0])
    a, b, V = 0.1, 0.05, 30.0
    ref = dict(area=jnp.asarray(10.0), span=jnp.asarray(8.0), chord=jnp.asarray(1.3))
    c = coefficients(F, M, a, b, 0.5 * 1.225 * V**2, ref)
    row = jnp.stack([c[k] for k in ("CL", "CD", "CY", "Cl", "Cm", "Cn")])
    lut = dict(axes=(jnp.array([a]), jnp.array([b])), data=row[None, None], dC=jnp.zeros((6, 3)),
               rates0=jnp.zeros(3), u_ref=jnp.zeros(0), ctl_pos=())  # fmt: skip
    st = awevsm.State(alpha=jnp.asarray(a), beta=jnp.asarray(b), airspeed=jnp.asarray(V), rho=jnp.asarray(1.225),
                      rates=jnp.zeros(3), controls=jnp.zeros(0))  # fmt: skip
    f, m = lut_loads(lut, ref, st)
    assert np.allclose(f, F, rtol=1e-13, atol=1e-10) and np.allclose(m, M, rtol=1e-13, atol=1e-10)


def test_prescribed_reel_out_function_integrates_to_the_length():
    """v_r(t) = 1 + 0.5 t: the line's length is L0 + t + t²/4 (RK4 is exact on it)."""
    traj, kite = None, awevsm.load_kite("megawes")
    from awevsm.simulation.start import from_state

    L = float(kite.params["tether"]["length"])
    q = awevsm.flight.rigid_body.dcm_quaternion(np.eye(3) * _NED[:, None], xp=np)
    start = dict(position=[L * 1.001, 0.0, 0.0], velocity=np.zeros(3), quaternion=q, rates=np.zeros(3))
    st = dataclasses.replace(from_state(kite, start, wind=0.0, g=0.0), tether_drag=False)
    traj = simulate(kite, st, 1.0, dt=0.01, aero="none", tether="simple", controller=None,
                    winch=lambda t: 1.0 + 0.5 * t)  # fmt: skip
    t = traj.t
    assert np.allclose(traj.length, L + t + 0.25 * t**2, rtol=0, atol=1e-9)
    assert np.allclose(traj.reel_out, 1.0 + 0.5 * t, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_force_controlled_winch_accelerates_at_its_limit_above_the_set_point():
    """On the megawes circle the tension (~1.5 MN) is above MegAWES' set-point 1.377 MN:
    the drum's acceleration r²(T − T_set)/J ≈ 700 m/s² is clipped at MegAWES' 5 m/s², so
    v_r = 5 t at first."""
    kite = awevsm.load_kite("megawes")
    cond = awevsm.TrimConditions.create(kite)
    opts = awevsm.TrimOptions(solver=BODY)
    tr = awevsm.trim(kite, cond, opts)
    assert float(tr.tether_tension) > awevsm.simulation.MEGAWES_WINCH["force_set"] * 1.05
    traj = simulate(kite, tr, 0.2, dt=0.01, conditions=cond, trim_options=opts, winch="force")
    assert traj.status.ok
    assert np.allclose(traj.reel_out, 5.0 * traj.t, rtol=0, atol=1e-9)
    assert np.allclose(traj.power, traj.tension * traj.reel_out, rtol=1e-12)


_SHARD = """
import json
import jax
import numpy as np
import jax.numpy as jnp
from jax.sharding import Mesh, NamedSharding, PartitionSpec
import awevsm
from awevsm.simulation import setup
from awevsm.simulation.simulate import run_program

kite = awevsm.load_kite("megawes").with_panels((16, 8, 4))
sol = awevsm.SolverOptions(wake="body", linear_solve="gauss")  # no LAPACK call in the program
opts = awevsm.TrimOptions(solver=sol)
cond = awevsm.TrimConditions.create(kite)
tr = awevsm.trim(kite, cond, opts)
cfg, P, y0, c0, _ = setup(kite, tr, conditions=cond, trim_options=opts)
f = jax.vmap(lambda W: run_program(cfg, dict(P, wind=dict(P["wind"], W=W)), y0, c0, 0.05, 21, 1)["y"][-1])
Ws = jnp.linspace(14.0, 16.0, 4)
mesh = Mesh(np.array(jax.devices()), ("batch",))
sh = NamedSharding(mesh, PartitionSpec("batch"))
ys = np.asarray(jax.jit(f, in_shardings=sh, out_shardings=sh)(jax.device_put(Ws, sh)))
y1 = np.asarray(jax.jit(f)(Ws))
print("RESULT " + json.dumps(dict(devices=jax.device_count(), diff=float(np.max(np.abs(ys - y1))),
                                  scale=float(np.max(np.abs(y1))), spread=float(np.ptp(y1[:, 1])))))
"""


@pytest.mark.slow
@pytest.mark.timeout(400)
def test_a_batch_of_runs_sharded_over_devices_equals_one_device():
    """Four runs (winds 14–16 m/s) vmapped and sharded over two CPU devices give the
    one-device numbers (the Γ solve's Gaussian elimination: no LAPACK call, which can
    deadlock on several CPU devices, jax-notes)."""
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=2"
    try:
        p = subprocess.run(
            [sys.executable, "-c", _SHARD], env=env, capture_output=True, text=True, timeout=300
        )
    except subprocess.TimeoutExpired:
        pytest.fail("the sharded runs did not finish in 300 s (deadlock?)")
    assert p.returncode == 0, p.stderr[-3000:]
    res = json.loads([x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1][7:])
    assert res["devices"] == 2
    assert res["spread"] > 1e-3  # the winds differ, and so do the runs
    assert res["diff"] <= 1e-12 * res["scale"]


@pytest.mark.slow
def test_free_flight_phugoid_and_short_period_in_time_match_avl():
    """Plane Vanilla (RobotLocomotion/avl runs/plane.avl with its mass file) in level
    flight at AVL's run-case speed, started 1 % fast: the airspeed's oscillation in time
    has AVL's phugoid frequency and decay within the flight-dynamics issue's phugoid
    tolerance (awevsm.validation.free_flight_avl.TOLERANCES)."""
    import warnings
    from importlib import resources

    from awevsm.simulation.start import from_flight_trim
    from awevsm.validation.free_flight_avl import TOLERANCES, reference

    ref = reference()["aircraft"]["plane"]
    avl = [complex(*m["eigenvalue"]) for m in ref["variants"]["rigid"]["modes"] if m["name"] == "phugoid"][0]
    base = resources.files("awevsm.validation") / "data" / "avl"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plane = awevsm.load_kite(base / ref["avl_file"], mass=base / ref["mass_file"])
    pitch = next(c for c in plane.controls if c.lower() == ref["pitch_control"].lower())
    opts = awevsm.FlightOptions(pitch_control=pitch, solver=BODY)
    tr = awevsm.flight_trim(plane, ref["velocity"], options=opts)
    start = from_flight_trim(plane, tr, altitude=500.0)
    start.y0[3:6] *= 1.01
    period = 2 * np.pi / abs(avl.imag)
    fly = simulate(plane, start, 3.0 * period, dt=0.02, controller=None, solver=BODY)
    assert fly.status.ok
    from scipy.optimize import curve_fit

    dv = fly.airspeed - float(tr.airspeed)
    k = fly.t > 0.3 * period  # past the short period's transient

    def damped(t, a, sigma, omega, phase, offset):
        return a * np.exp(sigma * t) * np.cos(omega * t + phase) + offset

    (_, sigma, omega, _, _), _ = curve_fit(
        damped, fly.t[k], dv[k], p0=[dv.max(), -0.02, abs(avl.imag), 0.0, 0.0]
    )
    lin = [
        m.eigenvalue for m in awevsm.modes(awevsm.linear_free_flight(plane, tr, opts)) if m.name == "phugoid"
    ][0]
    # The run against the simulator's own linear model (measured: 0.1 %), then AVL's
    # eigenvalue part by part (measured: −0.0253 + 0.6804i against −0.0241 + 0.6911i).
    assert abs(sigma / lin.real - 1) < 0.01 and abs(omega / abs(lin.imag) - 1) < 0.01
    tol = TOLERANCES["phugoid"]
    assert abs(sigma / avl.real - 1) < tol and abs(omega / abs(avl.imag) - 1) < tol

    # The short period (ζ ≈ 0.94: gone before it completes a cycle, so no curve fit of
    # one variable): a run started on the real part of its eigenvector, projected on
    # the mode's left eigenvector; log c(t) grows as λ t.
    model = awevsm.linear_free_flight(plane, tr, opts)
    i = next(k for k, m in enumerate(awevsm.modes(model)) if m.name == "short period")
    lam_sp = awevsm.modes(model)[i].eigenvalue
    lam, vec = np.linalg.eig(model.A)
    j = int(np.argmin(np.abs(lam - lam_sp)))
    alt = 500.0
    s0 = np.array(_y_to_free(jnp.asarray(start.y0), alt))
    s0[0:3] /= 1.01  # the trim's velocity (start.y0 was started 1 % fast above)
    v = np.real(vec[:, j]) / np.max(np.abs(vec[:, j])) * 1e-4 * float(tr.airspeed)
    start_sp = from_flight_trim(plane, tr, altitude=alt)
    start_sp = dataclasses.replace(start_sp, y0=np.array(_free_to_y(jnp.asarray(s0 + v), alt)))
    sp = simulate(plane, start_sp, 0.3, dt=0.001, controller=None, solver=BODY)
    assert sp.status.ok
    w = np.linalg.inv(vec)[j]
    y = np.column_stack([sp.position, sp.velocity, sp.quaternion, sp.rates])
    ds = np.asarray(jax.vmap(lambda y: _y_to_free(y, alt))(jnp.asarray(y))) - s0
    c = ds[:, :9] @ w[:9]  # the positions do not enter a mode with λ ≠ 0 (A's columns are zero)
    lr = np.log(c / c[0])
    k = (sp.t > 0.02) & (sp.t < 0.25)
    fit = complex(
        np.polyfit(sp.t[k], np.real(lr[k]), 1)[0], np.polyfit(sp.t[k], np.unwrap(np.imag(lr))[k], 1)[0]
    )
    # Against the linear model (measured: −14.3331 + 4.9677i against −14.3331 + 4.9677i),
    # then AVL's eigenvalue (−14.264 + 5.006i) within the flight-dynamics issue's
    # short-period tolerance.
    assert abs(fit - lam[j]) < 0.01 * abs(lam[j])
    avl_sp = [
        complex(*m["eigenvalue"]) for m in ref["variants"]["rigid"]["modes"] if m["name"] == "short period"
    ][0]
    assert abs(fit.real / avl_sp.real - 1) < TOLERANCES["short period"]
    assert abs(abs(fit.imag) / abs(avl_sp.imag) - 1) < TOLERANCES["short period"]


@pytest.mark.slow
def test_refreshed_chord_preconditioner_is_the_inverse_jacobian_and_keeps_the_run(coarse_circle):
    """Away from the start (another wind), the chord solve's refreshed preconditioner
    is two Newton–Schulz steps towards the inverse of the Γ residual's Jacobian
    (jax.jacfwd of the residual) from the start's inverse, the run with it is the run
    without it (the roots are the same to the tolerance), and it needs fewer chord steps
    per evaluation and never Newton."""
    from awevsm.simulation.model import chord_preconditioner, flight_state
    from awevsm.vsm.circulation import residual
    from awevsm.vsm.problem import point_problem, problem_static

    kite, cond, opts, tr = coarse_circle
    cfg, P, y0, c0, _ = setup(kite, tr, conditions=cond, trim_options=opts)
    P13 = dict(P, wind=dict(P["wind"], W=13.0))
    run = jax.jit(run_program, static_argnames=("cfg", "n_save", "every"))
    outs = {r: run(dataclasses.replace(cfg, refresh=r), P13, y0, c0, 0.1, 31, 1) for r in (0, 4)}
    a, b = outs[0], outs[4]
    assert int(a["code"][-1]) == 0 and int(b["code"][-1]) == 0
    assert np.max(np.abs(np.asarray(a["y"]) - np.asarray(b["y"]))[:, :3]) < 1e-7 * float(tr.x[1])
    ia, ib = (np.asarray(o["diag"]["gamma_status"])[1:, 2] for o in (a, b))
    assert ib.mean() < ia.mean()
    assert np.all(np.asarray(b["diag"]["gamma_status"])[:, 0] > 0.5)
    # The refreshed inverse at the run's last state.
    y, g = b["final_y"], b["gamma"][-1]
    j_inv = np.asarray(chord_preconditioner(cfg, P13, b["final_t"], y, g, P["geometry"].j_inv))
    st, _, _ = flight_state(cfg, P13, b["final_t"], y)
    sysm = P["geometry"]
    pr = point_problem(P["kite"], st, sysm.panels, sysm.ref, sysm.cp, sysm.aic)
    J = np.asarray(jax.jacfwd(lambda x: residual(problem_static(P["kite"], cfg.solver), x, pr))(g))
    # Two Newton–Schulz steps: with R = I − J X₀, I − J X = R⁴ exactly.
    eye = np.eye(J.shape[0])
    R = eye - J @ np.asarray(P["geometry"].j_inv)
    R4 = np.linalg.matrix_power(R, 4)
    assert np.max(np.abs((eye - J @ j_inv) - R4)) < 1e-12
    assert np.max(np.abs(R4)) < 1e-2 * np.max(np.abs(R))
