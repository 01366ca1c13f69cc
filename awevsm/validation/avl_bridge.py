"""AVL (optvl, optional) on an awevsm kite, for ``awevsm validate``."""

from __future__ import annotations

from awevsm.validation.avl_geometry import avl_run


def _even(kite):
    import dataclasses

    surfs = tuple(
        dataclasses.replace(s, panels=s.panels + (s.panels % 2 if s.mirror else 0))
        for s in kite.spec.surfaces
    )
    return dataclasses.replace(kite, spec=dataclasses.replace(kite.spec, surfaces=surfs))


def derivatives(kite, alpha_deg):
    """AVL's converged lattice (24 cosine strips per surface half)."""
    return avl_run(kite, alpha_deg, fine_nspan=24)


def forces(kite, alpha_deg):
    """AVL with its strips equal to awevsm's panels (odd counts made even)."""
    return avl_run(_even(kite), alpha_deg, nchord=8)
