"""`seca identify`: from rig logs to a hardware file (issue 16), beside the simulator.

- :mod:`.design`: the excitation experiments derived from a draft hardware file, their limits and the
  identifiability notes (``seca identify plan``); :mod:`.plan_file`: the plan folder that holds them
  (``plan.json``, one CSV per experiment, ``seca_experiments.h``/``.c``), written and read back;
- :mod:`.logs`: the log folder a rig produces and the fit reads (``read_logs``), hostile input refused;
- :mod:`.rig`: a virtual rig, every experiment of a plan run open-loop on seca's full-order plant
  (``seca identify rig``); :mod:`.scaled_truth`: a hardware file of given values, a truth scaled from a draft;
- :mod:`.drive`: the rig's drive (PWM, delay, dead time, current limit) and its table in a log folder
  (``drive.toml``);
- :mod:`.model`, :mod:`.estimator`, :mod:`.uncertainty`, :mod:`.result`, :mod:`.fit`: the fit (``seca identify
  fit``); its outputs: :mod:`.identified_file` (the identified hardware file), :mod:`.report` (the fit report),
  :mod:`.writer` (where they go, checked, and writing them).

It may import :mod:`seca.hardware.file` and :mod:`seca.simulation`, nothing above them; importing it does not import
SymPy (parsing a hardware file does, when a command runs). A refused input is one
:class:`seca.errors.IdentificationError`.
"""
