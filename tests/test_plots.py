"""Figures render with the Agg backend and hold what they claim."""

import numpy as np

import awevsm
from awevsm import plots


def _png(fig, tmp_path, name):
    p = tmp_path / name
    fig.savefig(p, dpi=60)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    return p


def test_geometry_and_spanwise_figures(tmp_path):
    k = awevsm.load_kite("elliptic-ar16-tails")
    fig = plots.geometry_figure(k)
    ax = fig.axes[0]
    n = k.spec.n_panels
    # One bound-vortex line, one chord line and two trailing legs per panel.
    assert len(ax.lines) >= 4 * n
    _png(fig, tmp_path, "geom.png")
    r = awevsm.solve(k, awevsm.State.create(np.deg2rad(4.0), airspeed=30.0))
    fig = plots.spanwise_figure(k, r)
    assert len(fig.axes) == 3 and len(fig.axes[0].lines) == 3  # one line per surface
    _png(fig, tmp_path, "span.png")


def test_polar_figure(tmp_path):
    a = np.array([0.0, 2.0, 4.0])
    fig = plots.polar_figure(a, {"VSM": (a * 0.1, a * 0.01)}, {"analytic": (a * 0.1, a * 0.01)})
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) == 2
    _png(fig, tmp_path, "polar.png")
