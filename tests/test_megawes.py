"""The built-in megawes against MegAWES' published aero table and operating points
(awevsm.validation.megawes_table; reference-data.md §2.2–2.4; docs/trim.md §7)."""

import math

import numpy as np
import pytest

import awevsm
from awevsm.validation import megawes_table as mt


def test_table_slope_is_above_the_lifting_line_bound():
    """Why C_L cannot be within 5 % over the whole table: its slope (least squares over
    −9…3°) exceeds 2π/(1 + 2/AR), the lift slope of an elliptic wing of 2π sections, the
    most any lifting line of AR b²/S gives."""
    kite = awevsm.load_kite("megawes")
    ar = float(kite.reference["span"]) ** 2 / float(kite.reference["area"])
    slope = np.polyfit(np.deg2rad(mt.ALPHA_DEG), mt.CL_TABLE, 1)[0]
    np.testing.assert_allclose(slope, 5.99, atol=0.01)  # reference-data.md: 0.1045 /deg
    assert slope > 2 * math.pi / (1 + 2 / ar) * 1.1


@pytest.mark.slow
def test_megawes_against_its_aero_table():
    """CD within 15 % over the table (−9…3°); CL within 5 % over −7…−3° and within 10 %
    over the rest; the parasitic items are reported apart from the wing's VSM drag."""
    c = mt.compare(awevsm.load_kite("megawes"))
    assert np.all(np.abs(c["CD_error"]) <= mt.CD_TOL), c["CD_error"]
    band = (mt.ALPHA_DEG >= -7) & (mt.ALPHA_DEG <= -3)
    assert np.all(np.abs(c["CL_error"][band]) <= mt.CL_TOL), c["CL_error"]
    assert np.all(np.abs(c["CL_error"]) <= 0.10), c["CL_error"]
    # The VSM's own slope, 0.0874 /deg, below the lifting-line bound of the test above.
    np.testing.assert_allclose(np.polyfit(mt.ALPHA_DEG, c["CL"], 1)[0], 0.0874, atol=0.002)
    wing = c["CD"] - c["CD_parasitic"]
    assert np.all(wing > 0) and np.all(c["CD_parasitic"] > 0)
    # L/D near C_L 1.43 (α = 0), the table value 10.6: within the CL and CD errors.
    assert abs(c["LD"][9] / c["LD_table"][9] - 1) < 0.10


@pytest.mark.slow
def test_megawes_trim_in_the_published_range():
    """W = 15 m/s, pitch −6°: R0 within the published circles (203.5–220.0 m) ± 5 %, the
    tension below the traction set-point (1.377 MN) and the design load, α ≤ alphaMax."""
    from awevsm import TrimConditions, TrimOptions, trim

    kite = awevsm.load_kite("megawes")
    r = trim(
        kite, TrimConditions.create(kite, pitch=math.radians(mt.TRIM_PITCH_DEG), wind=15.0), TrimOptions()
    )
    op = mt.OPERATING
    assert bool(r.converged)
    lo, hi = op["circle_radius"]
    assert 0.95 * lo <= float(r.R0) <= 1.05 * hi
    t = float(r.tether_tension)
    assert t <= op["traction_setpoint"] < op["design_load"]
    assert math.degrees(float(r.alpha)) <= op["alpha_max_deg"]
    # U0 is above the published 47–60 m/s (fixed tether, no reel-out): it is the
    # crosswind speed of the trimmed L/D. Loyd: U0 ≈ W·C_L/C_D,tot with the tether's
    # quarter-rule drag C_D,t d L0 / (4 S) added; within 10 % (the circle's rotation and
    # the pitch tilt the balance).
    c = r.coefficients
    line = kite.params["tether"]
    cd_tot = float(c["CD"]) + float(line["cd"] * line["diameter"] * line["length"]) / (
        4 * float(kite.reference["area"])
    )
    assert abs(float(r.U0) / (15.0 * float(c["CL"]) / cd_tot) - 1) < 0.10
