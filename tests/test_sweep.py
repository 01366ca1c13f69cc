"""awevsm.sweep: vmap equals a loop, chunked equals one batch, sharded equals unsharded,
design sweeps, the body-wake induction matrix built once, continuation through stall,
and the CLI's progress bar.

Kept fast: 12 panels, few distinct compiled shapes. The sharding test runs in
subprocesses (the device count must be set before jax starts) with a timeout, so a
deadlock fails in seconds instead of hanging the suite.
"""

import importlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import wing

import awevsm
from awevsm.analyses.batch import batch_shape, broadcast_states, grid
from awevsm.analyses.continuation import sweep_alpha
from awevsm.analyses.sweep import solve_batch
from awevsm.cli import app as cli

KITE = wing(panels=12, dihedral_deg=3.0)
COEFFS = ("CL", "CD", "CY", "Cl", "Cm", "Cn", "CDi_ff")
ALPHAS = np.deg2rad([-4.0, 0.0, 3.0, 7.0, 12.0])
BETAS = np.deg2rad([0.0, 6.0])
RATES = (0.01, -0.02, 0.03)


SWEEP = importlib.import_module("awevsm.analyses.sweep")


@pytest.fixture(scope="module", autouse=True)
def batched_program():
    """These tests are of the batched program: small batches too go through it here
    (a batch of at most LOOP_POINTS otherwise loops over awevsm.solve; tested below)."""
    old, SWEEP.LOOP_POINTS = SWEEP.LOOP_POINTS, 0
    yield
    SWEEP.LOOP_POINTS = old


@pytest.fixture(scope="module")
def states():
    return grid(alpha=ALPHAS, beta=BETAS, airspeed=20.0, p=RATES[0], q=RATES[1], r=RATES[2])


@pytest.fixture(scope="module")
def batch(states):
    return awevsm.sweep(KITE, states)  # one chunk of 10


def test_grid_and_broadcast_shapes(states):
    assert batch_shape(states) == (5, 2)
    assert states.rates.shape == (5, 2, 3) and states.controls.shape == (5, 2, 0)
    assert np.all(states.alpha[:, 0] == ALPHAS) and np.all(states.beta[0] == BETAS)
    g = grid(alpha=ALPHAS, airspeed=[15.0, 20.0, 25.0], q=[0.0, 0.1])
    assert batch_shape(g) == (5, 3, 2) and np.all(g.rates[0, 0, :, 1] == [0.0, 0.1])
    # A State with only α batched broadcasts the rest.
    b = broadcast_states(awevsm.State(alpha=ALPHAS, airspeed=20.0))
    assert b.airspeed.shape == (5,) and b.rates.shape == (5, 3) and b.controls.shape == (5, 0)
    with pytest.raises(awevsm.InputError, match="broadcast"):
        batch_shape(awevsm.State(alpha=np.zeros(3), beta=np.zeros(4)))
    with pytest.raises(awevsm.InputError, match="airspeed"):
        grid(alpha=0.1, airspeed=[20.0, -1.0])


def test_vmap_equals_loop(states, batch):
    assert batch.CL.shape == (5, 2) and batch.gamma.shape == (5, 2, 12)
    assert np.all(batch.status.converged)
    for i, a in enumerate(ALPHAS):
        for j, b in enumerate(BETAS):
            r = awevsm.solve(KITE, awevsm.State.create(a, b, 20.0, rates=RATES))
            # Not bit-equal: XLA compiles a batch and a single solve differently (where it
            # contracts a*b + c into an FMA), so values agree to rounding only.
            for c in COEFFS:
                np.testing.assert_allclose(
                    getattr(batch, c)[i, j], float(getattr(r, c)), rtol=1e-12, atol=1e-15
                )
            np.testing.assert_allclose(batch.gamma[i, j], np.asarray(r.gamma), rtol=1e-12, atol=1e-14)


def test_chunked_equals_single_batch_and_reports_progress(states, batch):
    done = []
    chunked = awevsm.sweep(KITE, states, chunk=4, progress=done.append)  # 3 chunks, the last padded
    assert done == [4, 4, 2]
    # To the last bit against one batch compiled at the same size: padding, position in
    # the batch and the number of chunks change nothing.
    flat = jax.tree_util.tree_map(lambda x: x.reshape((10,) + x.shape[2:]), states)
    for lo in (0, 6):
        one = awevsm.sweep(KITE, jax.tree_util.tree_map(lambda x, lo=lo: x[lo : lo + 4], flat), chunk=4)
        for name in (*COEFFS, "gamma", "alpha_eff", "cl"):
            got = getattr(chunked, name).reshape((10,) + getattr(chunked, name).shape[2:])[lo : lo + 4]
            np.testing.assert_array_equal(got, getattr(one, name), err_msg=name)
    # Against the single batch of all 10 (compiled at size 10): XLA's CPU code for
    # another batch size contracts a*b + c into FMAs and vectorises reductions
    # differently, so the values agree to rounding (measured ≤ 4e-16 relative).
    for name in (*COEFFS, "gamma"):
        np.testing.assert_allclose(getattr(chunked, name), getattr(batch, name), rtol=1e-14, atol=1e-16)
    np.testing.assert_array_equal(chunked.status.iterations, batch.status.iterations)
    lean = awevsm.sweep(KITE, states, chunk=4, distributions=False)
    assert lean.gamma is None and lean.cl is None
    np.testing.assert_array_equal(lean.CL, chunked.CL)


def test_small_sweep_loops_over_solve_and_equals_the_batch(states, batch, monkeypatch):
    """At most LOOP_POINTS points on one device: awevsm.solve point by point (its
    program is reused, no batched program is compiled), with the same results and the
    same progress reports as the batched program."""
    monkeypatch.setattr(SWEEP, "LOOP_POINTS", 256)
    size = SWEEP.sweep_program.cache_size()
    done = []
    looped = awevsm.sweep(KITE, states, chunk=4, progress=done.append)
    assert done == [4, 4, 2] and SWEEP.sweep_program.cache_size() == size
    for i, a in enumerate(ALPHAS):
        for j, b in enumerate(BETAS):
            r = awevsm.solve(KITE, awevsm.State.create(a, b, 20.0, rates=RATES))
            for c in (*COEFFS, "gamma", "alpha_eff", "cl"):
                np.testing.assert_array_equal(getattr(looped, c)[i, j], getattr(r, c), err_msg=c)
    for c in (*COEFFS, "gamma"):
        np.testing.assert_allclose(getattr(looped, c), getattr(batch, c), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(looped.status.iterations, batch.status.iterations)
    # A design sweep: each point its own kite (and geometry).
    spans = np.array([8.0, 12.0])
    st = awevsm.State(alpha=np.deg2rad(4.0), airspeed=20.0)
    design = awevsm.sweep(KITE, st, params={"wing.span": spans})
    for k, span in enumerate(spans):
        one = awevsm.solve(
            KITE.replace(**{"wing.span": span}), awevsm.State.create(np.deg2rad(4.0), airspeed=20.0)
        )
        np.testing.assert_allclose(design.CL[k], one.CL, rtol=1e-14)


def test_design_sweep_over_span_broadcasts_against_states():
    spans = np.array([8.0, 10.0, 12.0])
    st = awevsm.State(alpha=np.deg2rad([2.0, 6.0])[:, None], airspeed=20.0)  # batch (2, 1)
    r = awevsm.sweep(KITE, st, params={"wing.span": spans})  # → batch (2, 3)
    assert r.CL.shape == (2, 3)
    for i, a in enumerate(np.deg2rad([2.0, 6.0])):
        for j, s in enumerate(spans):
            ref = awevsm.solve(KITE.replace(**{"wing.span": s}), awevsm.State.create(a, airspeed=20.0))
            np.testing.assert_allclose(r.CL[i, j], float(ref.CL), rtol=1e-12)
    assert np.all(np.diff(r.CL, axis=1) > 0)  # more aspect ratio, more lift
    with pytest.raises(awevsm.InputError, match="wing.spam"):
        awevsm.sweep(KITE, st, params={"wing.spam": spans})
    with pytest.raises(awevsm.InputError, match="origin"):
        awevsm.sweep(KITE, st, params={"wing.origin": np.zeros((3, 2))})


def _shapes_in(jaxpr, out):
    for eqn in jaxpr.eqns:
        for v in eqn.outvars:
            out.add(tuple(getattr(v.aval, "shape", ())))
        for p in eqn.params.values():
            subs = p if isinstance(p, (list, tuple)) else [p]
            for s in subs:
                inner = getattr(s, "jaxpr", s)
                if hasattr(inner, "eqns"):
                    _shapes_in(inner, out)
    return out


@pytest.mark.parametrize("wake", ["body", "freestream"])
def test_body_wake_builds_the_induction_matrix_once_per_batch(states, wake):
    # With legs along body x the induction matrices do not depend on the state, so the
    # vmapped program computes them unbatched (three (2N, N) components: control
    # points and aerodynamic centres in one kernel) and shares them across the batch;
    # along V∞ every point needs its own (B, 2N, N).
    n, b = KITE.spec.n_panels, 10
    flat = jax.tree_util.tree_map(lambda x: x.reshape((b,) + x.shape[2:]), states)
    opts = awevsm.SolverOptions(wake=wake)
    jaxpr = jax.make_jaxpr(lambda k, s: solve_batch(k, s, {}, None, opts))(KITE, flat)
    shapes = _shapes_in(jaxpr.jaxpr, set())
    assert (2 * n, n) in shapes
    assert ((b, 2 * n, n) in shapes) == (wake == "freestream")


STALL_KITE = wing(span=8.0, root_chord=1.0, panels=16, airfoil="naca2412")
BODY = awevsm.SolverOptions(wake="body")


@pytest.mark.slow
def test_chord_sweep_equals_newton_through_stall():
    # One inverse Jacobian (at the median state, α = 12.5°, β = 2°) for α = 0 … 25°, β = 0, 4°,
    # with rates: the chord iteration converges the attached points; past stall it
    # cannot (the local slope changes sign), and those points are re-solved by
    # Newton. Either way each point lands on Newton's root.
    alphas = np.deg2rad(np.arange(0.0, 25.01, 2.5))
    st = grid(alpha=alphas, beta=np.deg2rad([0.0, 4.0]), airspeed=20.0, q=0.01)
    chord = awevsm.sweep(STALL_KITE, st, BODY, method="chord")
    newton = awevsm.sweep(STALL_KITE, st, BODY, method="newton")
    assert np.all(chord.status.converged) and np.all(newton.status.converged)
    for c in COEFFS:
        # The chord stops at a scaled residual of tol/100, Newton overshoots to rounding.
        np.testing.assert_allclose(getattr(chord, c), getattr(newton, c), rtol=1e-10, atol=1e-13, err_msg=c)
    np.testing.assert_allclose(chord.gamma, newton.gamma, rtol=1e-9, atol=1e-12)
    # The fallback did happen: on its own the chord iteration leaves points past stall
    # unconverged, and those are flagged, not returned as NaN.
    from awevsm.vsm.solve import reference_inverse, solve_shared

    flat = jax.tree_util.tree_map(lambda x: jnp.asarray(x.reshape((alphas.size * 2,) + x.shape[2:])), st)
    j_inv = reference_inverse(
        STALL_KITE, jax.tree_util.tree_map(lambda x: x[flat.alpha.shape[0] // 2], flat), BODY
    )
    raw = solve_shared(STALL_KITE, flat, j_inv, BODY)
    conv = np.asarray(raw.status.converged)
    assert conv.sum() >= conv.size // 2 and not conv.all()
    assert np.all(np.isfinite(np.asarray(raw.CL)))
    assert np.all(np.asarray(raw.status.residual)[~conv] > BODY.tol)


@pytest.mark.slow
def test_chord_sweep_is_chunk_independent_and_matches_solve(states):
    whole = awevsm.sweep(KITE, states, BODY)  # "auto": chord (wake along x, no params)
    chunked = awevsm.sweep(KITE, states, BODY, chunk=3)
    for name in COEFFS + ("gamma",):
        # The inverse Jacobian is the whole sweep's, not the chunk's; the products over
        # the batch are blocked differently for other chunk sizes (last bits).
        np.testing.assert_allclose(getattr(chunked, name), getattr(whole, name), rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(chunked.status.iterations, whole.status.iterations)
    for i in (0, 4):
        for j in (0, 1):
            s = jax.tree_util.tree_map(lambda x, i=i, j=j: x[i, j], states)
            r = awevsm.solve(KITE, s, BODY)
            for c in COEFFS:
                np.testing.assert_allclose(
                    getattr(whole, c)[i, j], float(getattr(r, c)), rtol=1e-11, atol=1e-14
                )


def test_sweep_method_is_checked(states):
    with pytest.raises(awevsm.InputError, match="method"):
        awevsm.sweep(KITE, states, method="bfgs")
    with pytest.raises(awevsm.InputError, match='wake "freestream"'):
        awevsm.sweep(KITE, states, method="chord")  # default wake: along V∞
    with pytest.raises(awevsm.InputError, match="params"):
        awevsm.sweep(KITE, states, BODY, params={"wing.span": 8.0}, method="chord")


@pytest.mark.slow
def test_warm_start_follows_the_branch_through_stall():
    # The AR 8 NACA 2412 wing of test_poststall: continuation from attached flow, and
    # a restart from Γ = 0 at 25° where the warm start finds no root (the branch folds).
    kite = wing(span=8.0, root_chord=1.0, panels=16, airfoil="naca2412")
    alphas = np.deg2rad(np.arange(0.0, 25.01, 1.0))
    ref = sweep_alpha(kite, alphas, state=awevsm.State.create(0.0, airspeed=20.0))
    assert ref.start[-1] == "restart" and set(ref.start[1:-1]) == {"warm"}
    done = []
    r = awevsm.sweep(kite, grid(alpha=alphas, airspeed=20.0), warm_start=True, progress=done.append)
    assert sum(done) == alphas.size  # the retry from Γ = 0 at 25° is not counted twice
    assert np.all(r.status.converged)
    np.testing.assert_allclose(r.CL, ref.CL, rtol=0, atol=1e-10)
    np.testing.assert_allclose(r.status.iterations[1:-1], ref.iterations[1:-1], atol=1)
    with pytest.raises(awevsm.InputError, match="warm_start"):
        awevsm.sweep(kite, awevsm.State.create(0.1), warm_start=True)


@pytest.mark.slow
def test_gauss_linear_solve_matches_lapack_and_differentiates():
    from awevsm.vsm.linalg import gauss_lu_factor, gauss_lu_solve

    rng = np.random.default_rng(3)
    a = np.eye(9) + rng.standard_normal((9, 9))
    b = rng.standard_normal(9)
    lu, perm = jax.jit(gauss_lu_factor)(a)
    lu_ref, _, perm_ref = jax.lax.linalg.lu(a)
    np.testing.assert_array_equal(perm, perm_ref)  # LAPACK's pivots
    np.testing.assert_allclose(lu, lu_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(gauss_lu_solve((lu, perm), b), np.linalg.solve(a, b), rtol=1e-13)
    # Reverse mode transposes the solve: d(w·A⁻¹b)/db = A⁻ᵀw.
    w = rng.standard_normal(9)
    g = jax.grad(lambda b: jnp.dot(w, gauss_lu_solve((lu, perm), b)))(b)
    np.testing.assert_allclose(g, np.linalg.solve(a.T, w), rtol=1e-12)
    # The implicit tangent of the whole solve through "gauss" (the primal is compared
    # with "lu" in the sharding test's subprocess).
    kite = wing(panels=8, dihedral_deg=3.0)

    def f(x, how):
        st = awevsm.State(alpha=x[0], beta=x[1], airspeed=20.0, rates=jnp.array([0.01, 0.0, 0.0]))
        r = awevsm.solve(kite, st, awevsm.SolverOptions(linear_solve=how))
        return jnp.stack([r.CL, r.Cl])

    x = jnp.array([0.1, 0.05])
    jac = jax.jit(jax.jacfwd(f), static_argnums=1)  # jitted: compiles once, ~4× faster here
    np.testing.assert_allclose(jac(x, "gauss"), jac(x, "lu"), rtol=1e-11)


# ---------------------------------------------------------------------- sharding

_SHARD_SCRIPT = textwrap.dedent(
    """
    import json, sys
    sys.path.insert(0, {tests!r})
    import numpy as np
    import awevsm
    from conftest import wing

    kite = wing(panels=12, dihedral_deg=3.0)
    states = awevsm.grid(alpha=np.deg2rad([-4.0, 0.0, 3.0, 7.0, 12.0]), beta=np.deg2rad([0.0, 6.0]),
                         airspeed=20.0, p=0.01, q=-0.02, r=0.03)
    gauss = awevsm.SolverOptions(linear_solve="gauss")
    runs = {{"1": awevsm.sweep(kite, states, gauss, devices=1, chunk=8),
            "1lu": awevsm.sweep(kite, states, devices=1, chunk=8),
            "4": awevsm.sweep(kite, states, gauss, devices=4, chunk=8),
            # Default options ("lu"): switched to "gauss" on several CPU devices (no deadlock).
            "4lu": awevsm.sweep(kite, states, devices=4, chunk=8),
            # Wake along x: the chord iteration with one inverse Jacobian (method "auto").
            "1c": awevsm.sweep(kite, states, awevsm.SolverOptions(wake="body"), devices=1, chunk=8),
            "4c": awevsm.sweep(kite, states, awevsm.SolverOptions(wake="body"), devices=4, chunk=8)}}
    import jax
    out = {{"devices": len(jax.devices())}}
    fields = ("CL", "CD", "CY", "Cl", "Cm", "Cn", "CDi_ff", "gamma")
    for k, r in runs.items():
        out[k] = {{f: np.asarray(getattr(r, f)).tolist() for f in fields}}
        out[k]["converged"] = bool(np.all(r.status.converged))
    print("RESULT " + json.dumps(out))
    """
)

_MULTIHOST_SCRIPT = textwrap.dedent(
    """
    import json, sys
    sys.path.insert(0, {tests!r})
    import jax
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator_address="127.0.0.1:{port}", num_processes=2, process_id={pid})
    import numpy as np
    import awevsm
    from conftest import wing

    kite = wing(panels=12, dihedral_deg=3.0)
    states = awevsm.grid(alpha=np.deg2rad([-4.0, 0.0, 3.0, 7.0, 12.0]), beta=np.deg2rad([0.0, 6.0]),
                         airspeed=20.0, p=0.01, q=-0.02, r=0.03)
    r = awevsm.sweep(kite, states, chunk=4)  # the mesh spans both processes' devices
    print("RESULT " + json.dumps(dict(processes=jax.process_count(), devices=jax.device_count(),
                                      CL=np.asarray(r.CL).tolist(), gamma=np.asarray(r.gamma).tolist())))
    """
)


def _popen(code: str, xla_flags: str | None):
    # The parent's flags without a device count (conftest's test flag among them).
    inherited = [f for f in os.environ.get("XLA_FLAGS", "").split() if "device_count" not in f]
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    if inherited or xla_flags:
        env["XLA_FLAGS"] = " ".join([*inherited, *([xla_flags] if xla_flags else [])])
    return subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


@pytest.fixture(scope="module", autouse=True)
def background():
    """The 4-device subprocess of the sharding test, started with the module's first test
    so that it compiles on the other core while the tests above run."""
    code = _SHARD_SCRIPT.format(tests=str(Path(__file__).parent))
    procs = {"sharded": _popen(code, "--xla_force_host_platform_device_count=4")}
    yield procs
    for proc in procs.values():
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def _result(proc):
    try:
        out, err = proc.communicate(timeout=150)  # a deadlock fails here, fast
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("sharded sweep did not finish in 150 s (deadlock?)")
    assert proc.returncode == 0, err[-3000:]
    line = [x for x in out.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT ") :])


@pytest.mark.timeout(300)  # the subprocess also has its own 150 s limit
def test_sharded_equals_unsharded(background):
    res = _result(background["sharded"])
    assert res["devices"] == 4
    for k in ("1", "1lu", "4", "4lu", "1c", "4c"):
        assert res[k]["converged"]
    for f, v in res["4c"].items():
        # The chord program has no LAPACK call, so it runs sharded as it is; the same
        # fusion/FMA reason as below for the last bits.
        np.testing.assert_allclose(res["1c"][f], v, rtol=1e-14, atol=1e-14, err_msg=f)
    for f, v in res["4"].items():
        if f == "converged":
            continue
        # Default options equal "gauss" there to the bit (they are switched to it: the
        # batched LAPACK LU deadlocks on several CPU devices).
        assert res["4lu"][f] == v, f
        # One device vs several: the sharded program goes through XLA's SPMD partitioner
        # and is fused differently, and XLA's CPU backend contracts a*b + c into FMAs
        # wherever fusion puts them together, so roundings differ (measured ≤ 4e-16
        # relative; asserted 1e-14). With FMA instructions off (XLA_FLAGS=
        # --xla_cpu_max_isa=AVX) Γ, CL, CY, Cl, Cm agree to the last bit (docs/scale.md).
        np.testing.assert_allclose(res["1"][f], v, rtol=1e-14, atol=1e-14)
        # "gauss" vs LAPACK's LU on one device: the same pivots, other roundings.
        np.testing.assert_allclose(res["1lu"][f], v, rtol=1e-13, atol=1e-14)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_two_processes_with_jax_distributed(batch):
    # Two processes of one CPU device each on this host, joined by jax.distributed
    # (gloo collectives): the mesh spans both, and every process gets the whole result.
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    tests = str(Path(__file__).parent)
    procs = [_popen(_MULTIHOST_SCRIPT.format(tests=tests, port=port, pid=i), None) for i in range(2)]
    results = [_result(p) for p in procs]
    for res in results:
        assert res["processes"] == 2 and res["devices"] == 2
        # Sharded vs one device: equal to rounding, as in test_sharded_equals_unsharded.
        np.testing.assert_allclose(res["CL"], batch.CL, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(res["gamma"], batch.gamma, rtol=1e-14, atol=1e-14)
    assert results[0] == results[1]


# --------------------------------------------------------------------------- CLI


def test_cli_sweep_progress_devices_and_warm_start(capsys, monkeypatch):
    # Chunks of 3 (a shape the CLI tests compile anyway); 7 points → 3 chunks.
    monkeypatch.setattr("awevsm.cli.common.CHUNK", 3)
    code = cli.main(
        ["sweep", "rectangular-ar10", "--alpha", "0:6:1", "--json", "--progress", "--devices", "1"]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "awevsm sweep" in err and "7/7" in err  # the tqdm bar, on stderr
    cold = json.loads(out)["points"]
    code = cli.main(
        ["sweep", "rectangular-ar10", "--alpha", "0:6:1", "--json", "--warm-start", "--no-progress"]
    )
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    warm = json.loads(out)["points"]
    assert [p["CL"] for p in warm] == pytest.approx([p["CL"] for p in cold], rel=1e-10, abs=1e-14)
    assert all(p["converged"] for p in warm)
    code = cli.main(["sweep", "rectangular-ar10", "--alpha", "0", "--devices", "64"])
    _, err = capsys.readouterr()
    assert code == 2 and "--devices" in err
