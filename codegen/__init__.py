"""Code generation: the one rendering context (``context.py``), one folder per backend with its expression printer
and templates (``backends/c/``, ``backends/numpy/``, ``backends/build/``), what the printers share (``printing.py``,
``cse.py``), the fault state machine described once for both controllers (``fault_machine.py``), rendering and the
manifest (``render.py``), the audit report (``report.py``); the shared templates are in ``templates/``."""
