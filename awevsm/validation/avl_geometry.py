"""Convert an awevsm kite (parametric surfaces) into the AVL harness' description.

Each AVL surface gets a section at every awevsm panel edge on its right half (or along
a fin), with one spanwise vortex between consecutive sections: AVL's strips are then
exactly awevsm's panels. This matters where surfaces meet, because both codes size the
core of the vortices seen from another surface by the strip width (AVL: VRCOREW = 2).
Mirrored surfaces need an even panel count (an edge on y = 0).
"""

import numpy as np

from awevsm.vsm.panels import parametric_sections


def _sections(s, p, t, **extra):
    """AVL section dicts at the static stations t of surface s."""
    le, chord, twist = (np.asarray(v) for v in parametric_sections(s, p, t))
    chord = np.maximum(chord, 1e-3 * chord.max())  # AVL needs a non-zero tip chord
    return [
        dict(xle=float(le[i, 0]), yle=float(le[i, 1]), zle=float(le[i, 2]), chord=float(chord[i]),
             ainc_deg=float(np.rad2deg(twist[i])), **extra)
        for i in range(t.size)
    ]  # fmt: skip


def avl_surfaces(kite, nchord=12, fine_nspan=None):
    """``fine_nspan``: instead of awevsm's strips, AVL's own converged lattice with that
    many cosine-spaced strips per surface (half), on the planform's own sections."""
    out = []
    for s, comp in zip(kite.spec.surfaces, kite.spec.components(), strict=True):
        assert s.kind == "parametric", "explicit surfaces are not converted"
        p = kite.params[s.name]
        ydup = 0.0 if s.mirror else None
        if fine_nspan:
            t = np.sin(0.5 * np.pi * np.linspace(0, 1, 17)) if s.planform == "elliptic" else np.array([0.0, 1.0])
            # AVL stops the process (exit 0!) when Nspan < number of section intervals.
            nspan = max(fine_nspan, 2 * (t.size - 1))
            out.append(dict(name=s.name, nchord=nchord, nspan=nspan, sspace=1.0, yduplicate=ydup,
                            component=int(comp) + 1, sections=_sections(s, p, t)))  # fmt: skip
            continue
        edge_t, _ = s.stations()
        if s.mirror:
            assert s.panels % 2 == 0, "use an even panel count for AVL comparisons"
            edge_t = edge_t[edge_t >= -1e-12]
            edge_t[0] = 0.0
        secs = _sections(s, p, edge_t, nspan=1, sspace=0.0)
        out.append(dict(name=s.name, nchord=nchord, nspan=None, yduplicate=ydup, component=int(comp) + 1,
                        sections=secs))  # fmt: skip
    return out


def avl_run(kite, alpha_deg, beta_deg=0.0, nchord=12, fine_nspan=None):
    import awevsm
    from awevsm.validation.avl import avl_derivatives

    ref = awevsm.reference_values(kite)
    return avl_derivatives(
        avl_surfaces(kite, nchord, fine_nspan),
        float(ref["area"]),
        float(ref["chord"]),
        float(ref["span"]),
        [float(x) for x in ref["point"]],
        alpha_deg,
        beta_deg,
    )
