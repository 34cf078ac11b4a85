"""`seca identify`: from rig logs to a hardware file (issue 16), beside the simulator.

- :mod:`.experiments`: the plan, the excitation experiments derived from a draft hardware file (``seca identify
  plan``), written as a plan folder (``plan.json``, one CSV per experiment, ``seca_experiments.h``/``.c``);
- :mod:`.logs`: the log folder a rig produces and the fit reads (``read_logs``), hostile input refused;
- :mod:`.rig`: a virtual rig, every experiment of a plan run open-loop on seca's full-order plant
  (``seca identify rig``).

It may import :mod:`seca.hardware.file` and :mod:`seca.simulation`, nothing above them; importing it does not import
SymPy (parsing a hardware file does, when a command runs).
"""

from __future__ import annotations

from seca.errors import HardwareError


class IdentificationError(HardwareError):
    """A plan folder, a log folder or a rig input broke a rule: ``key`` names the file (and column), ``rule`` the
    rule; one line, mapped to exit status 2 by the command line like every :class:`HardwareError`."""
