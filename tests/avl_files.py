"""Public AVL files (tests/data/avl/) and AVL's (optvl's) numbers on them, for
tests/test_avl_import.py and benchmarks/avl_import_vs_optvl.py.

AVL runs on the unchanged file in a subprocess with the file's folder as working
directory (relative AFILE paths; AVL stops the process on a file it rejects), at Mach 0
(awevsm is incompressible; the files' own Mach is ignored on both sides), α = 2°,
β = 0. Quantities: CL, CDi_ff (Trefftz plane) and the stability-axis derivatives CLa,
Cma, Cmq, CYb, Clb, Cnb, Clp, Cnr (per radian, per unit p̂′, q̂, r̂′).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data" / "avl"
FILES = ("rectangle", "aircraft", "supra", "vanilla", "vtail", "b737")
ALPHA = 2.0
QUANTITIES = ("CL", "CDi_ff", "CLa", "Cma", "Cmq", "CYb", "Clb", "Cnb", "Clp", "Cnr")
# Relative tolerances of issue #19 (CL, CLa 2 %; Cma, Cmq 8 %; lateral 10 %); CDi_ff 5 %.
TOL = dict(
    CL=0.02, CDi_ff=0.05, CLa=0.02, Cma=0.08, Cmq=0.08, CYb=0.10, Clb=0.10, Cnb=0.10, Clp=0.10, Cnr=0.10
)

# An AVL value below this is a zero by symmetry (e.g. Clb of a flat wing): compared absolutely.
ZERO = 1e-6

_RUNNER = r"""
import json, os, sys
path, alpha = sys.argv[1], float(sys.argv[2])
os.chdir(os.path.dirname(os.path.abspath(path)))
sys.stdout.flush()
saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
os.dup2(devnull, 1)  # AVL's Fortran WRITEs go to fd 1
try:
    import optvl
    s = optvl.OVLSolver(geo_file=os.path.basename(path))
    s.set_parameter("Mach", 0.0)
    s.set_variable("alpha", alpha)
    s.execute_run()
    t, d = s.get_total_forces(), s.get_stab_derivs()
finally:
    os.dup2(saved, 1)
keys = {"CLa": "dCL/dalpha", "Cma": "dCm/dalpha", "Cmq": "dCm/dq'", "CYb": "dCY/dbeta", "Clb": "dCl'/dbeta",
        "Cnb": "dCn'/dbeta", "Clp": "dCl'/dp'", "Cnr": "dCn'/dr'"}
out = {"CL": t["CL"], "CDi_ff": t["CDff"], **{k: d[v] for k, v in keys.items()}}
print("AVLJSON " + json.dumps(out, default=float))
"""


def avl(path: Path, alpha_deg: float = ALPHA) -> dict:
    """AVL's numbers on the file; AssertionError if AVL did not run it."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    p = subprocess.run(
        [sys.executable, "-c", _RUNNER, str(path), str(alpha_deg)],
        capture_output=True, text=True, timeout=300, cwd=str(path.parent), env=env,
    )  # fmt: skip
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("AVLJSON ")]
    assert p.returncode == 0 and lines, f"AVL did not run {path}:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}"
    return json.loads(lines[-1][len("AVLJSON ") :])


def awevsm_numbers(kite, wake: str = "body", alpha_deg: float = ALPHA) -> dict:
    import awevsm

    opts = awevsm.SolverOptions(wake=wake)
    state = awevsm.State.create(np.deg2rad(alpha_deg), airspeed=20.0)
    d = awevsm.stability_derivatives(kite, state, opts)
    r = awevsm.solve(kite, state, opts)
    assert bool(d.converged) and bool(r.converged)
    dd = d.as_dict()
    out = {"CL": float(r.CL), "CDi_ff": float(r.CDi_ff)}
    names = dict(CLa="CLa", Cma="Cma", Cmq="Cmq", CYb="CYb", Clb="Clb", Cnb="Cnb", Clp="Clp", Cnr="Cnr")
    out.update({k: dd[v] for k, v in names.items()})
    return out


def load(name: str):
    import awevsm

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return awevsm.load_kite(DATA / f"{name}.avl")
