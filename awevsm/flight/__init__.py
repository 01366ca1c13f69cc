"""Flight mechanics of the tethered kite: the trim in crosswind circular flight, its
sensitivities and linear stability, and the tether models.

(Named ``flight`` rather than ``trim`` so that the package does not share a name with the
function :func:`awevsm.trim`.)
"""
