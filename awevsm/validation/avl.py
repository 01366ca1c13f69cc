"""AVL reference values for the test-suite, computed with the PyPI package ``optvl``.

``optvl`` (written and checked against optvl 2.5.0) is Mark Drela and Harold
Youngren's AVL 3.x vortex-lattice code with a Python (f2py) interface.  This
module writes an AVL geometry file from a plain description of the lifting
surfaces, runs one AVL "OPER / x" case and returns the totals and the
stability-axis derivatives that AVL prints in its ``ST`` output.  Sections have
no ``AFILE``/``NACA`` line, so every section is a flat plate (thin-airfoil
theory, zero camber); there is no viscous drag (``CDp = 0``, ``CD == CDi``).

Axes and sign conventions
-------------------------
*Geometry* (the coordinates you give, ``xyzref`` too) is in AVL's geometry
axes: x aft (downstream), y towards the right wing tip, z up.

*Flow angles*: ``alpha`` positive nose up (wind from below), ``beta`` positive
when the wind comes from the right of the aircraft (nose to the left of the
wind).  The freestream in geometry axes is V (cos a cos b, -sin b, sin a cos b).

*Forces and moments* AVL reports in aircraft (Etkin/NASA) axes, not geometry
axes:

=====================  =====================================================
``CL``, ``CD``         stability axes: ``CD`` along (cos a, 0, sin a) of the
                       geometry axes (aft; beta is *not* included), ``CL``
                       normal to it and to y, positive up.  ``CD`` here is the
                       near-field induced drag ``CDi`` (``CD == CDi``);
                       ``CDff`` is the Trefftz-plane value.
``CY``                 side force, positive towards the right wing (+y).
                       Identical in body and stability axes.
``Cl``, ``Cn``         **stability axes** (AVL's ``Cl'tot``, ``Cn'tot``):
                       Cl positive right wing down, Cn positive nose right.
``Cm``                 pitching moment, positive nose up (same in body and
                       stability axes).
``CX``, ``CZ``,        body axes X forward, Y right, Z down (AVL's ``CXtot``,
``Cl_body``,           ``CZtot``, ``Cltot``, ``Cntot``).  At alpha = 0 they
``Cn_body``            equal the stability-axis values (CX = -CD, CZ = -CL).
=====================  =====================================================

All moments are about ``xyzref`` and normalised with ``sref``, ``bref`` (roll,
yaw) and ``cref`` (pitch).

*Derivatives* are AVL's stability-axis derivatives (``get_stab_derivs``), per
radian of alpha or beta, and per unit nondimensional *stability-axis* rate
p' b/(2V), q c/(2V), r' b/(2V) (p', r' roll and yaw rates about the
stability x and z axes, X forward, Z down).  ``CLa = dCL/dalpha``,
``Clb = dCl'/dbeta``, ``Cnr = dCn'/d(r' b/2V)`` and so on; the rolling and
yawing moments in them are the stability-axis ones.  (``CDp`` here is
dCD/d(p' b/2V), not AVL's profile-drag ``CDp``.)  ``Xnp`` is the neutral
point x (geometry axes) = ``xref - cref*Cma/CLa``.  ``body_axis`` holds
optvl's body-axis derivatives (keys like ``"dCl/dp"``), w.r.t. u, v, w, p, q,
r in body axes (X forward, Z down), as AVL's ``SB`` output.

optvl quirks found while writing this (optvl 2.5.0)
---------------------------------------------------
* ``OVLSolver`` copies ``libavl*.so`` into a fresh temp package and imports it,
  so that each instance has private Fortran COMMON blocks.  Shared objects are
  never unloaded, so every ``OVLSolver`` keeps its own library copy in memory for
  the rest of the process.  A loaded copy *can* be reused for another geometry (``avl()`` then
  ``loadgeo``; results are bit-identical to a fresh instance) but only if the
  new geometry has the same number of horseshoe vortices: the AIC arrays are
  allocated once per copy, and a different count gives garbage (smaller) or a
  segfault (larger) in ``execute_run``.  So we keep one library copy per
  vortex count (plus one "probe" copy that only loads files to count them):
  memory grows with the number of distinct mesh sizes, not with calls.
* The Fortran state is global, so calls are serialised with a lock (not
  thread-safe otherwise; separate processes, e.g. pytest-xdist, are fine).
* It needs a geometry file path (``loadgeo`` takes a 256-character string) or
  optvl's own input dict; we write a temp ``.avl`` file and delete it.
* ``set_variable("alpha", deg)`` and ``set_variable("beta", deg)`` take
  degrees; Mach goes through ``set_parameter("Mach", ...)``.
* ``get_total_forces()['Cl']``/``['Cn']`` are *body*-axis; the stability-axis
  ones are ``"Cl'"``/``"Cn'"``.  ``get_stab_derivs()`` keys look like
  ``"dCl'/dbeta"``, ``"dCn'/dr'"``, ``"dCm/dq'"``.
* It prints nothing on a normal run, but AVL's Fortran ``WRITE(*,...)``
  (warnings such as "Existing run cases will be used.") goes straight to file
  descriptor 1, past Python's ``sys.stdout``.  We point fd 1 at /dev/null
  while the Fortran code runs (gfortran flushes each WRITE, so nothing leaks
  out afterwards); pass ``quiet=False`` to see AVL's messages.
* Surfaces of different COMPONENTs see each other's vortices with a finite
  core (``VRCOREW = 2`` strip widths); surfaces of the same component use an
  (almost) zero core.  Each surface gets its own component unless the dict
  gives ``component``.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import sys
import tempfile
import threading

__all__ = [
    "avl_derivatives",
    "write_avl_file",
    "OPTVL_VERSION",
    "AVL_LOCK",
    "fortran_stdout_to_devnull",
    "avl_solver",
    "rectangular_wing",
]

#: Serialises calls into optvl's Fortran library (global state, not thread-safe).
AVL_LOCK = threading.Lock()
_LIBS = {}  # vortex count -> loaded copy of optvl's Fortran library (f2py module)
_PROBE = None  # library copy used only to count vortices of a geometry

# (returned key, optvl get_stab_derivs key)
_STAB_KEYS = [
    ("CLa", "dCL/dalpha"),
    ("CDa", "dCD/dalpha"),
    ("CYa", "dCY/dalpha"),
    ("Cla", "dCl'/dalpha"),
    ("Cma", "dCm/dalpha"),
    ("Cna", "dCn'/dalpha"),
    ("CLb", "dCL/dbeta"),
    ("CDb", "dCD/dbeta"),
    ("CYb", "dCY/dbeta"),
    ("Clb", "dCl'/dbeta"),
    ("Cmb", "dCm/dbeta"),
    ("Cnb", "dCn'/dbeta"),
    ("CLp", "dCL/dp'"),
    ("CDp", "dCD/dp'"),
    ("CYp", "dCY/dp'"),
    ("Clp", "dCl'/dp'"),
    ("Cmp", "dCm/dp'"),
    ("Cnp", "dCn'/dp'"),
    ("CLq", "dCL/dq'"),
    ("CDq", "dCD/dq'"),
    ("CYq", "dCY/dq'"),
    ("Clq", "dCl'/dq'"),
    ("Cmq", "dCm/dq'"),
    ("Cnq", "dCn'/dq'"),
    ("CLr", "dCL/dr'"),
    ("CDr", "dCD/dr'"),
    ("CYr", "dCY/dr'"),
    ("Clr", "dCl'/dr'"),
    ("Cmr", "dCm/dr'"),
    ("Cnr", "dCn'/dr'"),
]


def _optvl_version() -> str:
    try:
        import importlib.metadata

        return importlib.metadata.version("optvl")
    except Exception:  # pragma: no cover - optvl missing
        return "unknown"


OPTVL_VERSION = _optvl_version()


def _fmt(x: float) -> str:
    return f"{float(x):.10g}"


def write_avl_file(path, surfaces, sref, cref, bref, xyzref, mach=0.0, title="awevsm reference"):
    """Write an AVL geometry file (thin flat-plate sections, no symmetry plane).

    Each surface dict: ``name``; ``nchord`` (default 8); ``cspace`` (default 1.0,
    cosine); ``nspan``; ``sspace`` (default 1.0); ``yduplicate`` (float or None);
    optional ``component`` (int); ``sections``: list of dicts with ``xle, yle,
    zle, chord`` and optional ``ainc_deg`` (default 0), given from one end of
    the surface to the other (AVL: sections ordered left to right / bottom to
    top, i.e. increasing y or z for a YDUPLICATE'd half).
    """
    xr, yr, zr = (float(v) for v in xyzref)
    lines = [
        title,
        "#Mach",
        _fmt(mach),
        "#IYsym IZsym Zsym",
        "0 0 0.0",
        "#Sref Cref Bref",
        f"{_fmt(sref)} {_fmt(cref)} {_fmt(bref)}",
        "#Xref Yref Zref",
        f"{_fmt(xr)} {_fmt(yr)} {_fmt(zr)}",
        "#CDp",
        "0.0",
    ]
    for isurf, surf in enumerate(surfaces):
        secs = surf["sections"]
        if len(secs) < 2:
            raise ValueError(f"surface {surf.get('name')!r} needs at least two sections")
        name = str(surf.get("name", f"surface{isurf + 1}")).replace(" ", "_")
        nchord = int(surf.get("nchord", 8))
        cspace = float(surf.get("cspace", 1.0))
        # nspan None: the spanwise vortices are set per section (``nspan``/``sspace``
        # in each section dict), e.g. one vortex between consecutive sections.
        per_section = surf.get("nspan") is None
        head = f"{nchord} {_fmt(cspace)}"
        if not per_section:
            head += f" {int(surf['nspan'])} {_fmt(float(surf.get('sspace', 1.0)))}"
        lines += [
            "#" + "=" * 60,
            "SURFACE",
            name,
            "#Nchord Cspace [Nspan Sspace]",
            head,
            "COMPONENT",
            str(int(surf.get("component", isurf + 1))),
        ]
        if surf.get("yduplicate") is not None:
            lines += ["YDUPLICATE", _fmt(surf["yduplicate"])]
        for sec in secs:
            lines += [
                "SECTION",
                "#Xle Yle Zle Chord Ainc",
                " ".join(_fmt(sec[k]) for k in ("xle", "yle", "zle", "chord"))
                + " "
                + _fmt(sec.get("ainc_deg", 0.0))
                + (
                    f" {int(sec.get('nspan', 1))} {_fmt(float(sec.get('sspace', 0.0)))}"
                    if per_section
                    else ""
                ),
            ]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


@contextlib.contextmanager
def fortran_stdout_to_devnull(enabled=True):
    """Send file descriptor 1 (where Fortran writes) to /dev/null for a while."""
    if not enabled:
        yield
        return
    try:
        sys.stdout.flush()
    except Exception:  # pragma: no cover
        pass
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class _Holder:
    """Stands in for optvl.MExt.MExt: hands OVLSolver an already loaded library."""

    def __init__(self, module):
        self._module = module


def _fresh_library():
    """Load one more private copy of optvl's Fortran library (never freed)."""
    import optvl.optvl_class as oc
    from optvl import MExt as mext_mod

    module_dir = os.path.dirname(os.path.realpath(oc.__file__))
    so = [f for f in os.listdir(module_dir) if f.startswith("libavl") and f.endswith((".so", ".pyd"))][0]
    lib = mext_mod.MExt("libavl", os.path.basename(module_dir), "optvl", lib_so_file=so)._module
    lib.avl()
    return lib


def _nvor_of(geo_file):
    """Number of horseshoe vortices AVL makes for ``geo_file`` (loaded into a probe library)."""
    global _PROBE
    if _PROBE is None:
        _PROBE = _fresh_library()
    _PROBE.avl()
    _PROBE.loadgeo(geo_file)
    return int(_PROBE.CASE_I.NVOR)


def avl_solver(geo_file):
    """An optvl.OVLSolver for ``geo_file`` on a cached Fortran library of the right size.

    optvl 2.5.0 allocates its AIC arrays once per library copy, for the first
    geometry's vortex count, and reloading a geometry with another count gives
    garbage or a segfault.  So we keep one library per vortex count.
    """
    import optvl
    from optvl import MExt as mext_mod

    nvor = _nvor_of(geo_file)
    lib = _LIBS.get(nvor)
    if lib is None:
        lib = _LIBS[nvor] = _fresh_library()
    real = mext_mod.MExt
    mext_mod.MExt = lambda *a, **k: _Holder(lib)
    try:
        solver = optvl.OVLSolver(geo_file=geo_file)
    finally:
        mext_mod.MExt = real
    got = int(solver.get_avl_fort_arr("CASE_I", "NVOR"))
    if got != nvor:  # pragma: no cover - defensive
        raise RuntimeError(f"AVL vortex count changed between probe ({nvor}) and load ({got})")
    return solver


def avl_derivatives(
    surfaces, sref, cref, bref, xyzref, alpha_deg, beta_deg=0.0, mach=0.0, *, quiet=True
) -> dict:
    """Run AVL (optvl) on a geometry, thin-airfoil (flat camber, no airfoil file) sections.

    surfaces: list of dicts {name, nchord, nspan, sspace (AVL spacing parameter, e.g. 1.0 cosine,
              0 uniform), yduplicate (float or None), sections: list of {xle, yle, zle, chord,
              ainc_deg}}; optional per surface: cspace (chordwise spacing, default 1.0 cosine;
              nchord defaults to 8) and component (int, default one per surface).
    sref, cref, bref: reference area, chord and span; xyzref: moment reference point
              (geometry axes: x aft, y right, z up).
    alpha_deg, beta_deg: flow angles in degrees (beta > 0: wind from the right); mach: Mach number
              (Prandtl-Glauert).
    quiet: silence AVL's Fortran output (fd 1) during the run.

    Returns a dict with CL, CD (= CDi), CDi, CDff, CLff, CY, Cl, Cm, Cn (Cl, Cn stability axes),
    CX, CZ, Cl_body, Cn_body (body axes X fwd, Z down), e (span efficiency); the stability-axis
    derivatives CLa, CDa, CYa, Cla, Cma, Cna, CLb, ..., Cnb, CLp, ..., Cnp, CLq, ..., Cnq,
    CLr, ..., Cnr (per radian, per unit nondimensional rate pb/2V, qc/2V, rb/2V); Xnp (neutral
    point x); body_axis (optvl's body-axis derivative dict); optvl_version.  See the module
    docstring for the axes.
    """
    tmpdir = tempfile.mkdtemp(prefix="avlref_")
    try:
        path = os.path.join(tmpdir, "g.avl")
        write_avl_file(path, surfaces, sref, cref, bref, xyzref, mach=mach)
        with AVL_LOCK, fortran_stdout_to_devnull(quiet):
            s = avl_solver(path)
            s.set_variable("alpha", float(alpha_deg))
            s.set_variable("beta", float(beta_deg))
            for rate in ("roll rate", "pitch rate", "yaw rate"):
                s.set_variable(rate, 0.0)
            if mach:
                s.set_parameter("Mach", float(mach))
            s.execute_run()
            tot = s.get_total_forces()
            sd = s.get_stab_derivs()
            bd = s.get_body_axis_derivs()
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)

    out = {
        "CL": float(tot["CL"]),
        "CD": float(tot["CD"]),
        "CDi": float(tot["CDi"]),
        "CDff": float(tot["CDff"]),
        "CLff": float(tot["CLff"]),
        "CY": float(tot["CY"]),
        "Cl": float(tot["Cl'"]),
        "Cm": float(tot["Cm"]),
        "Cn": float(tot["Cn'"]),
        "CX": float(tot["CX"]),
        "CZ": float(tot["CZ"]),
        "Cl_body": float(tot["Cl"]),
        "Cn_body": float(tot["Cn"]),
        "e": float(tot["e"]),
    }
    if not all(math.isfinite(out[k]) for k in ("CL", "CD", "CY", "Cl", "Cm", "Cn")):
        raise RuntimeError(f"AVL returned non-finite coefficients (bad geometry?): {out}")
    for key, okey in _STAB_KEYS:
        out[key] = float(sd[okey])
    out["Xnp"] = float(sd["neutral point"])
    out["body_axis"] = {k: float(v) for k, v in bd.items()}
    out["optvl_version"] = OPTVL_VERSION
    return out


def rectangular_wing(span=10.0, chord=1.0, nspan=20, dihedral_deg=0.0, x=0.0, name="wing", nchord=8):
    """An :func:`avl_derivatives` surface dict: a flat rectangular wing of ``span`` and
    ``chord`` [m] with ``dihedral_deg``, its root leading edge at ``x``, mirrored about
    y = 0 (``nspan`` cosine strips per half, ``nchord`` chordwise)."""
    half = span / 2.0
    d = math.radians(dihedral_deg)
    return {
        "name": name,
        "nchord": nchord,
        "nspan": nspan,
        "sspace": 1.0,
        "yduplicate": 0.0,
        "sections": [
            {"xle": x, "yle": 0.0, "zle": 0.0, "chord": chord, "ainc_deg": 0.0},
            {"xle": x, "yle": half * math.cos(d), "zle": half * math.sin(d), "chord": chord, "ainc_deg": 0.0},
        ],
    }


if __name__ == "__main__":  # quick self-check: python tests/avl_reference.py
    import time

    t0 = time.perf_counter()
    r = avl_derivatives([rectangular_wing()], 10.0, 1.0, 10.0, (0.25, 0, 0), 2.0)
    print(f"optvl {OPTVL_VERSION}; first call {time.perf_counter() - t0:.3f} s")
    print(
        f"flat AR10: CLa={r['CLa']:.4f} CL={r['CL']:.5f} CDi={r['CDi']:.6f} "
        f"CL^2/(pi AR)={r['CL'] ** 2 / (math.pi * 10):.6f} e={r['e']:.4f} Clp={r['Clp']:.4f}"
    )
