"""The derivative rule of the induced velocity along the wake direction (awevsm.vsm.wake).

The rule replaces the tangent of the induction matrix; its derivatives of first and
second order, forward and reverse, must equal plain AD through the matrix.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import wing

import awevsm
from awevsm.vsm import circulation as solver
from awevsm.vsm import induction, wake

KITE = wing("tapered", span=8.0, root_chord=1.0, tip_chord=0.6, panels=6, dihedral_deg=8.0, sweep_deg=12.0)
AB0 = jnp.array([0.1, 0.07])  # α, β [rad]
S0 = jnp.array([1.0])  # geometry scale


PANELS = awevsm.build_panels(KITE)


def _induced(ab, scale, options, fixed_path, rule):
    """Induced velocities (2N·3,) at the control points and aerodynamic centres, from
    awevsm.vsm.wake.induced (``rule``) or the plain product with the matrix, at (α, β) =
    ``ab``. ``scale`` (1,) scales the whole geometry, so that its tangent reaches every
    array the matrices are built from (the kite builder stays out of these programs)."""
    state = awevsm.State.create(alpha=ab[0], beta=ab[1], airspeed=15.0)
    panels = jax.tree_util.tree_map(lambda a: a * scale[0], PANELS)
    cp = panels.control_points(options.model)
    fixed = induction.fixed_induction(KITE, panels, options, cp, True) if fixed_path else None
    _, _, cp, aic, aic_ac = induction.assemble_induction(KITE, state, options, panels, True, fixed)
    # Γ ∝ scale² (Γ ∝ scale would make u = AIC Γ scale-invariant).
    gamma = (1.0 + 0.3 * jnp.cos(jnp.arange(panels.n))) * ab[0] * scale[0] ** 2
    if rule:
        w_cp, w_ac = induction.wakes(KITE, panels, state, options, cp, fixed)
        u = (wake.induced(w_cp, aic, gamma), wake.induced(w_ac, aic_ac, gamma))
    else:
        u = (solver.induced(aic, gamma), solver.induced(aic_ac, gamma))
    return jnp.concatenate([v.ravel() for v in u])


CASES = [
    pytest.param(awevsm.SolverOptions(), False, id="VSM-5"),
    pytest.param(awevsm.SolverOptions(model="LLT", filaments=3), False, id="LLT-3"),
    pytest.param(awevsm.SolverOptions(), True, id="VSM-5-cached-parts"),
]


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def _both(transform, options, fixed_path):
    """``transform(f)(AB0, S0)`` for the induced velocities f(ab, scale) from the rule
    and from the plain product."""
    return tuple(
        jax.jit(transform(lambda ab, sc, r=rule: _induced(ab, sc, options, fixed_path, r)))(AB0, S0)
        for rule in (True, False)
    )


def _all(transforms, options, fixed_path):
    """``[t(f)(AB0, S0) for t in transforms]`` as pairs (rule, plain product), one
    program per side: the transforms share the matrices' primal computation, which XLA
    compiles once instead of once per transform."""
    sides = []
    for rule in (True, False):
        f = lambda ab, sc, r=rule: _induced(ab, sc, options, fixed_path, r)  # noqa: E731
        sides.append(jax.jit(lambda ab, sc, f=f: [t(f)(ab, sc) for t in transforms])(AB0, S0))
    return list(zip(*sides, strict=True))


def _wrt_ab(transform, f):
    """``transform`` with respect to (α, β) only: the geometry's tangents are symbolic
    zeros, the case the rule's wake term serves."""
    return lambda ab, sc: transform(lambda a: f(a, sc))(ab)


def _wrt_scale(transform, f):
    return lambda ab, sc: transform(lambda s: f(ab, s))(sc)


def test_rule_equals_plain_ad_first_order():
    """The default path (VSM, 5 filaments, the one-pass kernel): forward and reverse
    in (α, β) through the wake term, and forward in the geometry (the plain rule)."""
    options = awevsm.SolverOptions()
    np.testing.assert_array_equal(*_both(lambda f: f, options, False))
    for transform in (jax.jacfwd, jax.jacrev):
        assert _rel(*_both(lambda f, t=transform: _wrt_ab(t, f), options, False)) < 1e-12
    assert _rel(*_both(lambda f: _wrt_scale(jax.jacfwd, f), options, False)) < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("options, fixed_path", CASES)
def test_rule_equals_plain_ad_to_second_order(options, fixed_path):
    first = [lambda f, t=t: _wrt_ab(t, f) for t in (jax.jacfwd, jax.jacrev)]
    # Second order: ∂²/∂(α, β)², and the geometry gradient (reverse) of the (α, β)
    # derivatives, the design gradient of a stability derivative. The rule's output is
    # differentiated again, and in reverse mode its tangent is transposed.
    hess = lambda f: _wrt_ab(jax.jacfwd, _wrt_ab(jax.jacfwd, f))  # noqa: E731
    design = lambda f: _wrt_scale(jax.jacrev, _wrt_ab(jax.jacfwd, f))  # noqa: E731
    fwd, rev, h, d = _all([*first, hess, design], options, fixed_path)
    assert _rel(*fwd) < 1e-12 and _rel(*rev) < 1e-12
    assert _rel(*h) < 1e-11
    assert _rel(*d) < 1e-11


def test_normal_frame_is_orthonormal_on_both_sides_of_the_axis_switch():
    for w in ([1.0, 0.0, 0.0], [0.6, -0.3, 0.74], [0.1, 0.2, 0.97], [0.0, 0.0, -1.0]):
        w_hat = jnp.asarray(w) / np.linalg.norm(w)
        e = np.asarray(wake.normal_frame(w_hat))
        np.testing.assert_allclose(e @ e.T, np.eye(2), atol=1e-15)
        np.testing.assert_allclose(e @ np.asarray(w_hat), 0.0, atol=1e-15)


@pytest.mark.slow
def test_second_derivatives_through_the_solve_match_finite_differences():
    """∂²/∂(α, β)² of the coefficients (jacfwd of jacfwd through the Γ solve) and the
    span gradient of Clβ (reverse over forward), against central differences of the
    first derivatives."""
    opts = awevsm.SolverOptions(tol=1e-15, max_iter=40)

    def coefs(ab, span):
        kite = KITE.replace(**{"wing.span": span})
        r = awevsm.solve(kite, awevsm.State.create(alpha=ab[0], beta=ab[1], airspeed=15.0), opts)
        return jnp.stack([r.CL, r.CD, r.Cl, r.Cn])

    span = jnp.asarray(8.0)
    # One program for the Hessian (4, 2, 2) and, as its aux, the Jacobian (4, 2) the
    # differences are taken of: a separate first-order program would compile the solve's
    # tangent a second time.
    both = jax.jit(jax.jacfwd(lambda ab, sp: (jax.jacfwd(coefs)(ab, sp),) * 2, has_aux=True))
    hess = both(AB0, span)[0]

    def jac(ab, sp):
        return both(ab, sp)[1]

    for i in range(2):
        e = jnp.zeros(2).at[i].set(1e-5)
        fd = (np.asarray(jac(AB0 + e, span)) - np.asarray(jac(AB0 - e, span))) / 2e-5
        scale = np.max(np.abs(fd), axis=-1, keepdims=True)
        assert np.all(np.abs(np.asarray(hess[:, :, i]) - fd) <= 1e-6 * scale + 1e-12)
    grad_clb = jax.jit(jax.grad(lambda sp: jax.jacfwd(coefs)(AB0, sp)[2, 1]))(span)
    fd = (float(jac(AB0, span + 1e-4)[2, 1]) - float(jac(AB0, span - 1e-4)[2, 1])) / 2e-4
    assert abs(float(grad_clb) - fd) <= 1e-6 * abs(fd)
