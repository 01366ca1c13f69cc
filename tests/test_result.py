"""How a Result reaches the caller: one packed buffer, unpacked to NumPy views when
concrete and to traced arrays under a transformation (awevsm.vsm.result.pack / unpack).

Kept fast: a 10-panel wing with dihedral and a rate, so every field is non-trivial.
"""

import dataclasses
import pickle

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import wing

import awevsm
from awevsm.analyses.frozen import freeze, solve_frozen
from awevsm.vsm import geometry_cache, induction, result
from awevsm.vsm import solve as vsm_solve

KITE = wing(panels=10, dihedral_deg=4.0)
STATE = awevsm.State.create(0.09, 0.05, 21.0, 1.2, (0.01, -0.02, 0.03))
BODY = awevsm.SolverOptions(wake="body")


def test_concrete_result_is_numpy_views_equal_to_the_jax_result():
    r = awevsm.solve(KITE, STATE)
    # The Result of jax arrays, on the same (cached) geometry. It is another program
    # (and compiled with other options, awevsm._compile), which may round differently.
    opts = awevsm.SolverOptions()
    ref = vsm_solve.solve_jitted(KITE, STATE, opts, geometry=geometry_cache.known_geometry(KITE, opts))
    buffer = r.__dict__["_buffer"]
    leaves, ref_leaves = jax.tree_util.tree_leaves(r), jax.tree_util.tree_leaves(ref)
    assert len(leaves) == len(ref_leaves) == 20  # 16 fields, the status 4 leaves (with its reason)
    for a, b in zip(leaves, ref_leaves, strict=True):
        assert isinstance(a, np.ndarray) and not a.flags.writeable
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.dtype != np.float64 or np.shares_memory(a, buffer)  # slices of one buffer
        np.testing.assert_allclose(a, np.asarray(b), rtol=1e-14, atol=1e-18)
    assert r.status.converged.dtype == np.bool_ and r.status.iterations.dtype == np.int32
    assert r.status.reason.dtype == np.int32 and r.status.reason_name == "converged"
    assert r.ac.shape == (10, 3) and r.gamma.shape == (10,)
    assert bool(r.converged) and abs(float(r.CY)) > 1e-4 and abs(float(r.Cl)) > 1e-5


def test_lazy_fields_behave_like_a_plain_result():
    r = awevsm.solve(KITE, STATE)
    gamma = r.gamma
    assert r.gamma is gamma  # made once, then an ordinary attribute
    assert "CL=" in repr(r) and "converged=" in repr(r)
    back = pickle.loads(pickle.dumps(awevsm.solve(KITE, STATE)))
    np.testing.assert_array_equal(back.ac, r.ac)
    assert int(back.iterations) == int(r.iterations)
    moved = dataclasses.replace(r, CL=np.asarray(2.0))
    assert float(moved.CL) == 2.0 and moved.CD == r.CD
    doubled = jax.tree_util.tree_map(lambda x: 2 * x, awevsm.solve(KITE, STATE))
    np.testing.assert_array_equal(doubled.gamma, 2 * r.gamma)
    with np.testing.assert_raises(AttributeError):
        r.lift  # noqa: B018
    assert not hasattr(r, "__array__")


def test_traced_result_under_vmap_equals_concrete_solves():
    # Under vmap the packed vector is traced and the fields are sliced in the trace.
    alphas = jnp.array([0.02, 0.07, 0.12])
    batch = jax.vmap(lambda a: awevsm.solve(KITE, dataclasses.replace(STATE, alpha=a)))(alphas)
    assert isinstance(batch.gamma, jax.Array) and batch.ac.shape == (3, 10, 3)
    assert batch.status.converged.dtype == np.bool_ and batch.status.iterations.dtype == np.int32
    for i, a in enumerate(np.asarray(alphas)):
        one = awevsm.solve(KITE, dataclasses.replace(STATE, alpha=jnp.asarray(a)))
        for name in ("CL", "CD", "Cl", "Cn", "gamma", "alpha_eff", "cl", "force", "moment"):
            np.testing.assert_allclose(
                np.asarray(getattr(batch, name)[i]), getattr(one, name), rtol=1e-12, atol=1e-14
            )
        np.testing.assert_allclose(np.asarray(batch.ac[i]), one.ac, rtol=0, atol=1e-15)
        assert int(batch.iterations[i]) == int(one.iterations) and bool(batch.converged[i])


@pytest.mark.slow
def test_gradient_through_the_packed_result_matches_finite_differences():
    def cl(alpha):
        return awevsm.solve(KITE, dataclasses.replace(STATE, alpha=alpha)).CL

    g = jax.grad(cl)(jnp.asarray(0.09))
    h = 1e-6
    fd = (float(cl(jnp.asarray(0.09 + h))) - float(cl(jnp.asarray(0.09 - h)))) / (2 * h)
    assert abs(float(g) / fd - 1.0) < 1e-6


@pytest.mark.slow
def test_frozen_result_is_numpy_and_equals_solve():
    system = freeze(KITE, BODY)
    r = solve_frozen(system, KITE, STATE, BODY)
    ref = awevsm.solve(KITE, STATE, BODY)
    assert isinstance(r.CL, np.ndarray) and isinstance(r.gamma, np.ndarray)
    np.testing.assert_allclose(r.gamma, ref.gamma, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(r.CL, ref.CL, rtol=1e-11)


def test_geometry_is_built_once_per_concrete_kite_and_follows_changes():
    kite = wing(panels=10, dihedral_deg=4.0)
    opts = awevsm.SolverOptions()
    first = geometry_cache.known_geometry(kite, opts)
    assert geometry_cache.known_geometry(kite, opts) is first  # cached
    assert geometry_cache.known_geometry(kite, awevsm.SolverOptions(filaments=3)) is not first  # per options
    # Built inside the solve (the traced-kite path) or cached: the same numbers.
    fresh = result.unpack(np.asarray(vsm_solve.solve_packed(kite, STATE, opts)))
    cached = awevsm.solve(kite, STATE)
    for a, b in zip(jax.tree_util.tree_leaves(cached), jax.tree_util.tree_leaves(fresh), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    # A parameter replaced in place (the params dict is mutable) gives new panels.
    kite.params["wing"]["span"] = jnp.asarray(12.0)
    assert geometry_cache.known_geometry(kite, opts) is not first
    longer = awevsm.solve(kite, STATE)
    direct = result.unpack(np.asarray(vsm_solve.solve_packed(kite, STATE, opts)))
    np.testing.assert_allclose(longer.CL, direct.CL, rtol=1e-12)
    assert abs(float(longer.CL) - float(cached.CL)) > 1e-3  # a longer wing, more lift slope
    assert float(np.max(longer.ac[:, 1])) > 5.9


@pytest.mark.parametrize(
    "opts", [awevsm.SolverOptions(), awevsm.SolverOptions(filaments=3), awevsm.SolverOptions(model="LLT")]
)
def test_host_geometry_equals_the_traced_formulas(opts):
    """A concrete kite's cached geometry is built in NumPy on the host; the traced
    formulas (a traced kite, grad w.r.t. its parameters) give the same arrays to
    rounding. Two surfaces, so the cross-component cores are in it."""
    kite = awevsm.load_kite("elliptic-ar16-ht")
    geometry_cache.clear_geometry_cache()
    host = geometry_cache.known_geometry(kite, opts)

    def traced(k):
        panels = awevsm.build_panels(k)
        return panels, induction.fixed_induction(k, panels, opts, panels.control_points(opts.model), True)

    ref = jax.jit(traced)(kite)
    assert jax.tree_util.tree_structure(host) == jax.tree_util.tree_structure(ref)
    (bound, (r, u), d2), (bound_ref, (r_ref, u_ref), d2_ref) = host[1], ref[1]
    # Each panel array at its own scale; the three components of a vector field at the
    # field's (a component that is zero up to rounding is no scale of its own).
    panels, panels_ref = jax.tree_util.tree_leaves(host[0]), jax.tree_util.tree_leaves(ref[0])
    pairs = [((a,), (b,)) for a, b in zip(panels, panels_ref, strict=True)]
    pairs += [(bound, bound_ref), (r, r_ref), (u, u_ref), ((d2,), (d2_ref,))]
    for got, want in pairs:
        scale = max(float(np.max(np.abs(w))) for w in want)
        for a, b in zip(got, want, strict=True):
            assert isinstance(a, jax.Array) and not isinstance(a, jax.core.Tracer)
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=1e-14 * scale)


def test_no_geometry_cache_for_numpy_leaves_or_a_traced_kite():
    """(Derivatives with respect to the kite, through panels built inside the solve,
    are checked against finite differences in tests/test_autodiff.py.)"""
    kite = wing(panels=10)
    numpy_kite = dataclasses.replace(kite, params=jax.tree_util.tree_map(np.asarray, kite.params))
    opts = awevsm.SolverOptions()
    assert geometry_cache.known_geometry(numpy_kite, opts) is None  # NumPy arrays can change in place
    seen = []
    jax.jit(lambda k: seen.append(geometry_cache.known_geometry(k, opts)) or 0.0)(kite)
    assert seen == [None]
    # A concrete kite closed over inside a jit: its panels belong to that trace and
    # are not cached (no tracer escapes); outside, the kite gets concrete panels.
    fresh = wing(panels=10)
    cl = jax.jit(lambda a: awevsm.solve(fresh, dataclasses.replace(STATE, alpha=a)).CL)(0.09)
    geometry = geometry_cache.known_geometry(fresh, opts)
    assert not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(geometry))
    np.testing.assert_allclose(cl, awevsm.solve(fresh, STATE).CL, rtol=1e-12)


def test_flat_inputs_round_trip_and_kites_of_one_structure_share_a_program():
    """awevsm._flat: a concrete solve passes the kite and its cached geometry as a few
    buffers (one per trailing shape) with a static layout."""
    from awevsm import _flat

    opts = awevsm.SolverOptions()
    kite = wing(panels=10, dihedral_deg=4.0)
    tree = (kite, geometry_cache.known_geometry(kite, opts))
    buffers, layout = _flat.pack(tree)
    n_leaves = len(jax.tree_util.tree_leaves(tree))
    assert len(buffers) < n_leaves // 4
    back = jax.jit(_flat.unpack, static_argnums=1)(buffers, layout)
    assert jax.tree_util.tree_structure(back) == jax.tree_util.tree_structure(tree)
    for a, b in zip(jax.tree_util.tree_leaves(back), jax.tree_util.tree_leaves(tree), strict=True):
        np.testing.assert_array_equal(a, b)
    # Leaves marked alone get their own buffers (the Newton loop's x̂, ẑ and chord).
    panels = tree[1][0]
    mine, _ = _flat.pack(tree, alone=geometry_cache.own_buffer)
    assert len(mine) == len(buffers) + 4
    for name in ("x_hat", "z_hat", "chord", "ac"):
        assert any(
            b.shape == getattr(panels, name).shape and np.array_equal(b, getattr(panels, name)) for b in mine
        )
    # Another span, same structure: an equal layout, so no new program.
    other = wing(panels=10, dihedral_deg=4.0, span=14.0)
    r = awevsm.solve(kite, STATE)
    size = vsm_solve.solve_program.cache_size()
    r_other = awevsm.solve(other, STATE)
    assert vsm_solve.solve_program.cache_size() == size
    assert _flat.pack((other, geometry_cache.known_geometry(other, opts)))[1] == layout
    assert float(r_other.CL) > float(r.CL) + 1e-3  # larger aspect ratio: more lift slope
    # Another panel count: another layout.
    coarse = wing(panels=8, dihedral_deg=4.0)
    assert _flat.pack((coarse, geometry_cache.known_geometry(coarse, opts)))[1] != layout
    # Mixed dtypes are not packed.
    assert _flat.pack((jnp.zeros(3), jnp.zeros(2, dtype=jnp.int32))) is None


@pytest.mark.slow
def test_body_wake_caches_the_whole_vortex_system():
    """With the wake along x nothing of the vortex system depends on the state: a
    concrete solve takes it, Trefftz matrix included, from the cache (VortexSystem)
    and gives the one-pass numbers; the frozen solve shares the same matrices."""
    kite = wing(panels=10, dihedral_deg=4.0)
    system = geometry_cache.known_geometry(kite, BODY)
    assert isinstance(system, induction.VortexSystem) and system.matrices.shape == (70, 10)
    cached = awevsm.solve(kite, STATE, BODY)
    one_pass = result.unpack(np.asarray(vsm_solve.solve_packed(kite, STATE, BODY)))
    for a, b in zip(jax.tree_util.tree_leaves(cached), jax.tree_util.tree_leaves(one_pass), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
    assert abs(float(cached.CDi_ff)) > 1e-4 and int(cached.status.iterations) == 3
    frozen = freeze(kite)
    np.testing.assert_allclose(frozen.matrices, system.matrices, rtol=0, atol=1e-13)  # jit vs jit
    # Derivatives with respect to the state through the cached system: as through the
    # one-pass solve (traced state, so the cache is not used there).
    # Zero rates, so that the stability-axis α column is the plain ∂/∂α.
    s = awevsm.State.create(0.09, 0.05, 21.0, 1.2)
    d_cached = awevsm.stability_derivatives(kite, s, BODY).stability[:, 0]
    rows = np.array([0, 1, 2, 6, 4, 7])  # CL, CD, CY, Cl_s, Cm, Cn_s in pack's order

    def coefficients(a):
        return result.pack(vsm_solve.solve_jitted(kite, dataclasses.replace(s, alpha=a), BODY))[rows]

    d_one = jax.jacfwd(coefficients)(0.09)
    np.testing.assert_allclose(d_cached, d_one, rtol=1e-10, atol=1e-12)


def test_a_new_reference_point_moves_the_moments_of_a_cached_kite():
    """Kite.replace of reference.point on a kite solved before: the cached geometry must
    not keep the old point (it did, silently: the moments came back unchanged). At zero
    rates the loads do not depend on the point, so M_new = M_old + (p_old − p_new) × F."""
    kite = wing(panels=10, dihedral_deg=4.0)
    st = awevsm.State.create(0.08, 0.03, 20.0)
    old = awevsm.solve(kite, st)
    p_new = np.array([0.7, 0.1, -0.2])
    moved = kite.replace(**{"reference.point": p_new})
    new = awevsm.solve(moved, st)
    np.testing.assert_allclose(new.force, old.force, rtol=1e-13)
    np.testing.assert_allclose(new.moment, old.moment + np.cross(-p_new, old.force), rtol=1e-12, atol=1e-10)
