"""One VSM solve of one kite: geometry → polars → vortex system → wake → Γ solve → loads.

Modules, in the order the data flows through them: :mod:`~awevsm.vsm.geometry`
(surfaces and panels), :mod:`~awevsm.vsm.polars` (section C_l, C_d, C_m),
:mod:`~awevsm.vsm.state` (flight state), :mod:`~awevsm.vsm.vortex` and
:mod:`~awevsm.vsm.wake` (filament kernels and the wake), :mod:`~awevsm.vsm.circulation`
(the Γ residual, its Newton solve and implicit rule), :mod:`~awevsm.vsm.loads` and
:mod:`~awevsm.vsm.parasitic` (forces and moments), :mod:`~awevsm.vsm.solve` (the public
:func:`~awevsm.solve`).
"""
