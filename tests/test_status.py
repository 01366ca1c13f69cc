"""One Status for every iterative result (awevsm.status): the reason codes of the Γ
solve, batched statuses, the packed result's reason, and the code → word tables."""

import jax
import jax.numpy as jnp
import numpy as np
from conftest import wing

import awevsm
from awevsm.status import MESSAGES, REASONS, Status, reason_code

KITE = wing(panels=8)
STATE = awevsm.State.create(0.08)


def test_converged_solve_has_reason_converged():
    r = awevsm.solve(KITE, STATE)
    assert isinstance(r.status, Status) and bool(r.converged)
    assert int(r.status.reason) == 0 and r.status.reason_name == "converged"


def test_solve_stopped_at_max_iter_says_so():
    r = awevsm.solve(KITE, STATE, awevsm.SolverOptions(max_iter=1))
    assert not bool(r.converged) and int(r.iterations) == 1
    assert r.status.reason_name == "max_iter"


def test_nan_input_is_nonfinite_not_raised():
    # Under jit the state is traced, so the host checks cannot reject the NaN.
    r = jax.jit(lambda a: awevsm.solve(KITE, awevsm.State.create(a)))(jnp.nan)
    assert not bool(r.converged) and not np.isfinite(float(r.residual))
    assert Status(*(np.asarray(x) for x in jax.tree_util.tree_leaves(r.status))).reason_name == "nonfinite"


def test_batched_statuses_under_vmap():
    alphas = jnp.array([0.02, 0.08])
    r = jax.vmap(lambda a: awevsm.solve(KITE, awevsm.State.create(a)))(alphas)
    assert r.status.reason.shape == (2,) and r.status.reason.dtype == jnp.int32
    np.testing.assert_array_equal(np.asarray(r.status.reason), 0)
    one = jax.vmap(lambda a: awevsm.solve(KITE, awevsm.State.create(a), awevsm.SolverOptions(max_iter=1)))(
        alphas
    )
    assert list(Status(*(np.asarray(x) for x in jax.tree_util.tree_leaves(one.status))).reason_name) == [
        "max_iter",
        "max_iter",
    ]


def test_derivatives_and_sweep_carry_a_status():
    d = awevsm.stability_derivatives(KITE, STATE)
    assert isinstance(d.status, Status) and bool(d.converged) and d.status.reason_name == "converged"
    s = awevsm.sweep_alpha(KITE, [0.0, 0.05])
    assert isinstance(s.status, Status) and s.status.reason.shape == (2,)
    np.testing.assert_array_equal(s.status.converged, s.converged)


def test_message_and_reason_name_follow_the_table():
    codes = np.arange(len(REASONS), dtype=np.int32)
    s = Status(np.zeros(4, bool), np.zeros(4), np.zeros(4, np.int32), codes)
    assert list(s.reason_name) == list(REASONS)
    assert list(s.message) == [MESSAGES[k] for k in REASONS]
    for code, name in enumerate(REASONS):
        one = Status(np.asarray(False), np.asarray(0.0), np.asarray(0), np.asarray(code, np.int32))
        assert one.reason_name == name and one.message == MESSAGES[name]


def test_reason_code_precedence():
    got = reason_code(
        jnp.array([True, False, False, False]),
        jnp.array([0.0, jnp.nan, 1.0, 1.0]),
        jnp.array([3, 2, 60, 5]),
        60,
    )
    np.testing.assert_array_equal(np.asarray(got), [0, 2, 1, 3])
