"""Many solves of one kite: α sweeps and grids, continuation, frozen induction, stability
derivatives, downwash at the tail and look-up tables."""
