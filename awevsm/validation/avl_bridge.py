"""AVL (optvl, optional) on an awevsm kite, for ``awevsm validate``."""

from __future__ import annotations

from awevsm.validation.avl_geometry import avl_run


def even_panels(kite):
    """The kite with every mirrored surface's panel count made even: AVL mirrors
    half-surfaces, so awevsm's panels then have an edge on y = 0 as AVL's strips do."""
    return kite.with_panels([s.panels + (s.panels % 2 if s.mirror else 0) for s in kite.spec.surfaces])


def derivatives(kite, alpha_deg):
    """AVL's converged lattice (24 cosine strips per surface half)."""
    return avl_run(kite, alpha_deg, fine_nspan=24)


def forces(kite, alpha_deg):
    """AVL with its strips equal to awevsm's panels (odd counts made even)."""
    return avl_run(even_panels(kite), alpha_deg, nchord=8)
