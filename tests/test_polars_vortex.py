"""Polar interpolation and Biot–Savart kernels against closed forms."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import awevsm
from awevsm.io import polar_files
from awevsm.vsm import polars, vortex


@pytest.fixture(scope="module")
def naca2412():
    t = polar_files.load_airfoil("naca2412")
    return t, polars.PolarSet.build([t])


def test_table_points_reproduced_exactly(naca2412):
    t, ps = naca2412
    cl, cd, cm = polars.evaluate(ps, np.zeros(t.alpha.size, int), jnp.asarray(t.alpha))
    np.testing.assert_allclose(np.asarray(cl), t.cl, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(cd), t.cd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(cm), t.cm, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_interpolation_is_c1(naca2412):
    # The derivative is continuous across every node (and across the table ends into
    # the flat-plate extension, and at ±180°): one-sided AD slopes agree.
    _, ps = naca2412
    nodes = np.asarray(ps.alpha[0])
    nodes = nodes[nodes < np.pi][1:]
    f = lambda a: polars.evaluate(ps, np.zeros(a.shape[0], int), a)[0]  # noqa: E731
    slope = jax.vmap(jax.grad(lambda a: f(a[None])[0]))
    h = 1e-9
    left, right = slope(jnp.asarray(nodes - h)), slope(jnp.asarray(nodes + h))
    scale = np.max(np.abs(np.asarray(left)))
    assert np.max(np.abs(np.asarray(left - right))) < 1e-5 * scale
    # The slope is finite everywhere from -180° to 180° (no clamping, no kinks to ∞).
    grid = jnp.linspace(-np.pi, np.pi, 2001)
    s = slope(grid)
    assert np.all(np.isfinite(np.asarray(s)))
    assert abs(float(slope(jnp.array([np.deg2rad(2.0)]))[0]) - 6.0) < 1.0


def test_extrapolation_reaches_flat_plate(naca2412):
    _, ps = naca2412
    a = jnp.deg2rad(jnp.array([-90.0, 45.0, 90.0, 135.0]))
    cl, cd, _ = polars.evaluate(ps, np.zeros(4, int), a)
    np.testing.assert_allclose(np.asarray(cl), np.sin(2 * np.asarray(a)), atol=1e-12)
    assert float(cd[2]) > 1.9


def test_xfoil_style_data_needs_its_reader():
    with pytest.raises(awevsm.InputError, match="columns"):
        polar_files.read_polar_csv("alpha,CL\n0,0\n1,0.1\n")


def test_thin_airfoil_is_linear():
    ps = polars.PolarSet.build(["thin"])
    a = jnp.linspace(-0.5, 0.5, 11)
    cl, cd, cm = polars.evaluate(ps, np.zeros(11, int), a)
    np.testing.assert_allclose(np.asarray(cl), 2 * np.pi * np.asarray(a), rtol=1e-14)
    assert float(jnp.max(jnp.abs(cd))) == 0.0 and float(jnp.max(jnp.abs(cm))) == 0.0


def comp(v):
    return tuple(jnp.asarray(v, float)[..., i] for i in range(3))


def test_segment_long_filament_is_2d_vortex():
    # A 2000 m filament seen from 1 m: u = Γ/(2πh), direction ê_Γ × r̂.
    u = vortex.segment(comp([0.0, 0.0, 1.0]), comp([-1000.0, 0.0, 0.0]), comp([1000.0, 0.0, 0.0]), 0.0)
    np.testing.assert_allclose(np.array(u), [0.0, -1 / (2 * np.pi), 0.0], rtol=1e-6, atol=1e-12)


def test_semi_infinite_is_half_vortex_at_its_start():
    u = vortex.semi_infinite(comp([0.0, 2.0, 0.0]), comp([0.0, 0.0, 0.0]), comp([1.0, 0.0, 0.0]), 0.0)
    np.testing.assert_allclose(np.array(u), [0.0, 0.0, 1 / (4 * np.pi * 2.0)], rtol=1e-14)


def test_kernels_regular_on_filament_and_at_zero_distance():
    # On the filament, at its end points, and for a zero-length filament: finite zero
    # velocity and finite gradients.
    def speed(p, a, b):
        u = vortex.segment(comp(p), comp(a), comp(b), 1e-3)
        v = vortex.semi_infinite(comp(p), comp(a), comp([1.0, 0.0, 0.0]), 1e-3)
        return sum(x**2 for x in u) + sum(x**2 for x in v)

    for p, a, b in (
        ([0.5, 0, 0], [0, 0, 0], [1, 0, 0]),
        ([0.0, 0, 0], [0, 0, 0], [1, 0, 0]),
        ([0.3, 0.2, 0], [0, 0, 0], [0, 0, 0]),
        ([2.0, 0, 0], [0, 0, 0], [1, 0, 0]),
    ):
        args = [jnp.asarray(x, float) for x in (p, a, b)]
        val = speed(*args)
        grads = jax.grad(speed, argnums=(0, 1, 2))(*args)
        assert np.isfinite(float(val))
        assert all(np.all(np.isfinite(np.asarray(g))) for g in grads)


def test_core_removes_singularity_smoothly():
    # u(h) = Γ h /(2π √(h⁴ + δ⁴)) for a long filament (Leishman's R⁴ variant of the
    # Scully core, as AVL): finite at h = 0, Biot–Savart far out.
    delta = 0.1
    hs = np.array([0.0, 0.05, 0.1, 1.0])
    u = [vortex.segment(comp([0.0, 0.0, h]), comp([-1e4, 0, 0]), comp([1e4, 0, 0]), delta)[1] for h in hs]
    np.testing.assert_allclose(
        -np.array(u, float), hs / (2 * np.pi * np.sqrt(hs**4 + delta**4)), rtol=1e-6, atol=1e-12
    )


def test_induction_matrix_matches_direct_sum():
    k = awevsm.parse_kite(
        {
            "surfaces": [
                {
                    "name": "w",
                    "planform": "rectangular",
                    "span": 4.0,
                    "root_chord": 1.0,
                    "panels": 3,
                    "dihedral_deg": 10.0,
                }
            ]
        }
    )
    p = awevsm.build_panels(k)
    from awevsm.vsm.geometry import edge_left

    P = jnp.array([[0.7, 0.3, 0.4]])
    aic = vortex.induction_matrix(
        vortex.Lattice.create(p, edge_left(k.spec), 0.0, 5), P, jnp.array([1.0, 0.0, 0.0])
    )
    for i in range(3):
        direct = np.zeros(3)
        for a, b in ((p.A_te[i], p.A[i]), (p.A[i], p.B[i]), (p.B[i], p.B_te[i])):
            direct += np.array(vortex.segment(comp(P[0]), comp(a), comp(b), 0.0))
        direct += np.array(vortex.semi_infinite(comp(P[0]), comp(p.B_te[i]), comp([1.0, 0, 0]), 0.0))
        direct -= np.array(vortex.semi_infinite(comp(P[0]), comp(p.A_te[i]), comp([1.0, 0, 0]), 0.0))
        np.testing.assert_allclose(np.asarray(aic[0, i]), direct, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("filaments", [pytest.param(3, marks=pytest.mark.slow), 5])  # 3: ~9 s
def test_fixed_parts_plus_semi_infinite_filaments_equal_the_one_pass_matrix(filaments):
    # awevsm.solve caches induction_fixed per concrete kite and adds the filaments along
    # V∞ per call; the sum must be the one-pass matrix, with cross-surface cores and
    # the own-bound mask, for wake directions with sideslip.
    from awevsm.vsm.geometry import edge_left, edge_surface, panel_surface
    from awevsm.vsm.induction import induction_points

    k = awevsm.load_kite("elliptic-ar16-tails")
    p = awevsm.build_panels(k)
    opts = awevsm.SolverOptions(filaments=filaments)
    points, own = induction_points(p, opts, p.control_points("VSM"), True)
    surf = panel_surface(k.spec)
    lattice = vortex.Lattice.create(p, edge_left(k.spec), 1e-3, filaments, surf, edge_surface(k.spec), 2.0)
    kw = dict(point_surface=np.concatenate([surf, surf]), skip_own_bound=own)
    fixed = vortex.induction_fixed(lattice, points, **kw)
    for a, b in ((0.1, 0.0), (0.3, -0.2)):
        d = jnp.array([np.cos(a) * np.cos(b), -np.sin(b), np.sin(a) * np.cos(b)])
        one = vortex.induction_components(lattice, points, d, **kw)
        two = vortex.induction_from_fixed(lattice, fixed, d)
        scale = max(float(jnp.max(jnp.abs(x))) for x in one)
        for x, y in zip(one, two, strict=True):
            np.testing.assert_allclose(np.asarray(y), np.asarray(x), rtol=0, atol=1e-13 * scale)


def test_trefftz_drag_equals_quadratic_form_on_two_surfaces():
    # Two surfaces: two runs of edges. The drag (matrix-free, K·(LΓ)) must equal
    # −½ Γ·QΓ, and Q must equal the per-horseshoe sum of projected 2-D vortices.
    from awevsm.vsm.geometry import edge_left

    k = awevsm.parse_kite(
        {
            "surfaces": [
                {"name": "w", "planform": "tapered", "span": 6.0, "root_chord": 1.0, "tip_chord": 0.5,
                 "panels": 5, "dihedral_deg": 8.0, "sweep_deg": 10.0},
                {"name": "h", "planform": "rectangular", "span": 2.0, "root_chord": 0.4, "panels": 3,
                 "origin": [3.0, 0.0, 0.3]},
            ]
        }
    )  # fmt: skip
    p = awevsm.build_panels(k)
    left = edge_left(k.spec)
    d = jnp.array([0.99, 0.05, 0.1]) / np.sqrt(0.99**2 + 0.05**2 + 0.1**2)
    gamma = jnp.asarray(np.random.default_rng(0).normal(size=p.n))
    lattice = vortex.Lattice.create(p, left, 0.0)
    q = np.asarray(vortex.trefftz_matrix(lattice, d))
    drag = float(vortex.trefftz_drag(lattice, gamma, d))
    np.testing.assert_allclose(drag, -0.5 * float(gamma @ q @ gamma), rtol=1e-13)

    dn = np.asarray(d)
    proj = lambda x: np.asarray(x) - np.outer(np.asarray(x) @ dn, dn)  # noqa: E731
    edges, a, b, m = proj(p.edges), proj(p.A), proj(p.B), proj(p.ac)
    direct = np.zeros((p.n, p.n))
    for i in range(p.n):
        s = b[i] - a[i]
        n_i = np.cross(dn, s) / np.linalg.norm(s)
        for j in range(p.n):
            for e, sign in ((left[j], -1.0), (left[j] + 1, 1.0)):
                r = m[i] - edges[e]
                w = np.cross(dn, r) / (2 * np.pi * (r @ r))
                direct[i, j] += sign * np.linalg.norm(s) * (w @ n_i)
    np.testing.assert_allclose(q, direct, rtol=1e-12, atol=1e-14)


def test_materialize_is_exact_identity_under_transformations():
    # awevsm._xla.materialize (an identity product that stops XLA from fusing the panel
    # geometry into every influence-matrix entry) must change no value, no derivative.
    from awevsm._xla import materialize

    rng = np.random.default_rng(1)
    tree = {"a": jnp.asarray(rng.normal(size=(5, 3)) * 1e3), "b": jnp.asarray(rng.normal(size=7)),
            "i": jnp.arange(4), "s": jnp.asarray(1e-300)}  # fmt: skip
    out = jax.jit(materialize)(tree)
    for k in tree:
        assert out[k].dtype == tree[k].dtype and out[k].shape == tree[k].shape
        np.testing.assert_array_equal(np.asarray(out[k]), np.asarray(tree[k]))

    def f(x):
        m = materialize({"x": x, "y": jnp.sin(x)})
        return jnp.sum(m["x"] ** 2 + m["y"])

    x = jnp.asarray(rng.normal(size=6))
    np.testing.assert_allclose(jax.grad(f)(x), 2 * x + jnp.cos(x), rtol=1e-15)
    np.testing.assert_allclose(jax.jacfwd(f)(x), 2 * x + jnp.cos(x), rtol=1e-15)
    np.testing.assert_allclose(jax.vmap(f)(jnp.stack([x, 2 * x])), [f(x), f(2 * x)], rtol=1e-15)


def _full_search(xt, a):
    return jnp.sum(xt[..., 1:-1] <= a[..., None], axis=-1)


@pytest.mark.parametrize("dense", [False, True])
def test_bucket_segment_is_the_full_search(naca2412, dense):
    """The O(1) bucket lookup of an α segment (polars.segment) names the segment a
    search over the whole row names, at random angles, at every node and at the
    floats either side of it; ``dense``: a table with nodes 1e-4 rad apart, so that a
    bucket holds several (a window of more than one)."""
    t, ps = naca2412
    if dense:
        a = np.concatenate(
            [np.linspace(-0.3, -0.1, 9), np.linspace(0.0, 0.004, 41), np.linspace(0.1, 0.3, 9)]
        )
        t = polars.AirfoilTable("dense", a, 2 * np.pi * a, 0.01 + a**2, 0 * a)
        ps = polars.PolarSet.build([t])
        assert ps.window > 1
    x = np.asarray(ps.alpha)[0, 0]
    nodes = x[np.abs(x) < 4]
    rng = np.random.default_rng(1)
    a = np.concatenate(
        [rng.uniform(-np.pi, np.pi, 3000), nodes, np.nextafter(nodes, -9), np.nextafter(nodes, 9)]
    )
    a = jnp.asarray(a[(a >= -np.pi) & (a < np.pi)])
    xt = jnp.broadcast_to(jnp.asarray(x), (a.size, x.size))
    zero = np.zeros(a.size, int)
    seg = jax.jit(lambda xt, a: polars.segment(ps, zero, zero, xt, a))(xt, a)
    np.testing.assert_array_equal(np.asarray(seg), np.asarray(jax.jit(_full_search)(xt, a)))
