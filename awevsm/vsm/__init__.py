"""One VSM solve of one kite: geometry → polars → vortex system → wake → Γ solve → loads.

Modules, in the order the data flows through them: :mod:`~awevsm.vsm.geometry`
(surfaces and kites) and :mod:`~awevsm.vsm.panels` (their discretisation),
:mod:`~awevsm.vsm.polars` (section C_l, C_d, C_m), :mod:`~awevsm.vsm.state` (flight
state), :mod:`~awevsm.vsm.controls` (the controls' effect on the sections),
:mod:`~awevsm.vsm.vortex` and :mod:`~awevsm.vsm.wake` (filament kernels on a
:class:`~awevsm.vsm.vortex.Lattice`, and the wake), :mod:`~awevsm.vsm.induction` (a
kite's induction matrices) and :mod:`~awevsm.vsm.geometry_cache` (built once per
concrete kite), :mod:`~awevsm.vsm.problem` (the :class:`~awevsm.vsm.circulation.GammaProblem`
of a state), :mod:`~awevsm.vsm.circulation` and :mod:`~awevsm.vsm.linalg` (the Γ
residual, its Newton solve and implicit rule), :mod:`~awevsm.vsm.loads` and
:mod:`~awevsm.vsm.parasitic` (forces and moments), :mod:`~awevsm.vsm.result` (the
:class:`~awevsm.vsm.result.Result` and its packed buffer), :mod:`~awevsm.vsm.sections`
(each section of a Γ solution against its polar's stall, for diagnosis), :mod:`~awevsm.vsm.solve`
(the public :func:`~awevsm.solve`, batches on one vortex system, the state Jacobian).
"""
