"""Batched simulation of a sweep's units: N units of the full-order plant (1)-(10) integrated at once, driven by
the batch NumPy controller (``Controller(params, batch=N)``), with the same per-sample arithmetic as the
single-unit loop of :mod:`seca.simulation.loop` (and so the same numbers, tested). One module per concept:
:mod:`.units` (a unit as files), :mod:`.params` (the batched controller's ``Params``), :mod:`.lanes`, :mod:`.library`
and :mod:`.step` (the compiled block plant, its cache, the RK4 step), :mod:`.plant` (the batched plant),
:mod:`.free_space` and :mod:`.engagement` (the batched experiments), :mod:`.rows` (the columns of a chunk) and
:mod:`.run` (the run of units, batched or one by one).

A unit is files: :func:`.units.single_unit_hardware` gives its hardware TOML and its scenario documents, which
``seca simulate --hardware FILE --scenario FILE`` runs alone. Both routes here start from them:

- the plant: each unit's :class:`~seca.simulation.plant.PlantParameters` come from
  :func:`~seca.simulation.scenario.plant_parameters` on the unit's scenario, one column per unit; the RK4 step
  (``_step_function``) is CasADi's C of that function, compiled once per process for blocks of 8 units (one
  vector register; :func:`.step.compiled_step`, checked bit for bit against the virtual machine before use), or
  CasADi's ``Function.map(N, "serial")`` over the columns (``SECA_SWEEP_PLANT=casadi``: the same numbers, 4x
  slower); no threads, Dask's workers give the parallelism. PWM quantization, the computation delay, the
  disturbance torque and, in engagement, the clutch's mu(slip, T) and F_n are applied per unit with NumPy, as
  ``Plant.advance`` and ``simulate_engagement`` do for one;
- the controller, ``mode = "shared"``: the nominal generated controller for every unit (one ``Controller``);
  ``mode = "per_unit"`` (end-of-line calibration): each unit's controller is the generation from its *measured*
  values: the drawn true values of the calibrated tolerances, times 1 + e with e ~ N(0, sigma) where the sweep
  states a measurement error (``[per_unit.measurement_error]``; else an ideal measurement); the uncalibrated
  ones stay nominal in the unit's file. The generated NumPy code is the same text for every hardware file except
  ``DEFAULT_PARAMS`` (its stages print ``params.<name>``), so the regeneration is the unit's ``Params`` (the
  hardware values, the default gains and the derived constants exactly as ``seca generate`` computes them, by
  :func:`seca.codegen.context.parameter_values`), and the batch runs one ``Controller`` whose ``Params`` fields are
  arrays of the units' values: every stage broadcasts them.

Equality: the batch performs, per unit, the single-unit route's IEEE operations in its order (elementwise NumPy,
the same CasADi expression per column, the metrics on contiguous copies of the unit's rows), so a unit's numbers
are bit for bit those of ``seca simulate`` and of any other grouping (tested). Cost: the plant's RK4 (20
substeps x 4 stages, about 11,700 operations a sample) is most of it.

Importing this package does not import SymPy (the backend and the per-unit parameters do when a run needs them).
"""
