"""Figures render with the Agg backend and hold what they claim."""

import os
import subprocess
import sys

import matplotlib
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

import awevsm
from awevsm import plots


def _png(fig, tmp_path, name):
    p = tmp_path / name
    fig.savefig(p, dpi=60)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    return p


@pytest.mark.slow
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


@pytest.mark.slow  # a lumped-tether trim compiled for this test alone (~25 s)
def test_trim_figure_draws_the_trim_forces_and_tether(tmp_path):
    import awevsm.flight as T

    # The test suite's MegAWES (wing 16, HT 8, VT 4 panels, as in test_trim): the same
    # compiled lumped-tether trim.
    k = awevsm.load_kite("megawes")
    k = k.with_panels((16, 8, 4))
    r = T.trim(k, T.TrimConditions.create(k, pitch=0.0, wind=15.0), T.TrimOptions(tether="lumped"))
    assert bool(r.converged)
    backend = matplotlib.get_backend()
    fig = plots.trim_figure(r, "megawes, lumped")
    assert matplotlib.get_backend() == backend
    a1, a2 = fig.axes
    # Left: one bar group per force source but the total, its heights the trim's forces in kN.
    names = [n for n in r.forces if n != "total"]
    assert [c.get_label() for c in a1.containers] == names
    heights = {}
    for c in a1.containers:
        assert len(c.patches) == 3
        h = np.array([b.get_height() for b in c.patches])
        np.testing.assert_allclose(h, np.asarray(r.forces[c.get_label()]) / 1e3, rtol=1e-12, atol=1e-12)
        centres = np.array([b.get_x() + b.get_width() / 2 for b in c.patches])
        assert np.all(np.abs(centres - np.arange(3)) < 0.5)  # grouped at x_R, y_R, z_R
        heights[c.get_label()] = h
    total = sum(heights.values())
    assert np.abs(total).max() < 1e-9 * np.abs(heights["aero"]).max()  # the bars balance
    assert "[kN]" in a1.get_ylabel()
    assert [t.get_text() for t in a1.get_xticklabels()][:1] == ["x_R (flight)"]
    # Right: the tether from the kite (CG at the origin) to the ground station, y_R–z_R, in m.
    lines = {ln.get_label(): ln for ln in a2.lines}
    pos = np.asarray(r.tether_positions)
    assert pos.shape[0] == T.TrimOptions().lumped.particles + 2
    np.testing.assert_array_equal(lines["tether"].get_xdata(), pos[:, 1])
    np.testing.assert_array_equal(lines["tether"].get_ydata(), pos[:, 2])
    assert list(lines["kite CG"].get_xdata()) == [0.0] and list(lines["kite CG"].get_ydata()) == [0.0]
    np.testing.assert_allclose(lines["circle axis"].get_xdata(), -float(r.x[1]))
    assert "y_R [m]" in a2.get_xlabel() and "z_R [m]" in a2.get_ylabel() and a2.yaxis_inverted()
    assert f"R0 {float(r.x[1]):.1f} m" in fig.get_suptitle() and fig.get_suptitle().startswith("megawes")
    # Rendered by the Agg canvas: an image of the figure's size that is not blank.
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())
    w, h = fig.get_size_inches() * fig.dpi
    assert img.shape == (round(h), round(w), 4) and len(np.unique(img.reshape(-1, 4), axis=0)) > 50
    _png(fig, tmp_path, "trim.png")


def test_trim_figure_leaves_the_backend_alone():
    # A Jupyter kernel's inline backend, and no pyplot: the figure must neither switch the
    # backend nor import pyplot (the old trim_cli figure called matplotlib.use("Agg")).
    # A stand-in for the TrimResult: the attributes the figure reads.
    code = """if True:
        import io, sys
        from types import SimpleNamespace
        import numpy as np
        import matplotlib
        from awevsm import plots
        before = matplotlib.get_backend()
        assert before == "module://matplotlib_inline.backend_inline", before
        f = {"aero": np.array([1e5, 2e3, -1.7e6]), "tether": np.array([-1e5, -5e5, 1.7e6]),
             "centrifugal": np.array([0.0, 4.98e5, 0.0]), "gravity": np.zeros(3), "total": np.zeros(3)}
        r = SimpleNamespace(forces=f, x=np.array([148.0, 288.0, 0.023, -0.2, -0.1, 0.3]), converged=True,
                            tether_positions=np.array([[0.0, 0.0, 0.0], [0.0, -288.0, 955.0]]))
        fig = plots.trim_figure(r)
        fig.savefig(io.BytesIO(), format="png")
        assert matplotlib.get_backend() == before, matplotlib.get_backend()
        assert "matplotlib.pyplot" not in sys.modules
        assert fig.get_suptitle().startswith("U0 148.0 m/s")
    """
    env = dict(os.environ, MPLBACKEND="module://matplotlib_inline.backend_inline")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
