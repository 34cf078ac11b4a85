"""The simulator beside the pipeline: the full-order plant (:mod:`.plant`), the scenario file and the true plant it
describes (:mod:`.scenario`, :mod:`.faults`), the desired motion (:mod:`.references`), the controllers compared
(:mod:`.baselines`), the closed loop (:mod:`.loop`), the metrics (:mod:`.metrics`) and the paper's experiments
(:mod:`.experiments`); the generated controller as a backend (:mod:`.backends`, loading only code seca generated
into its own private cache), the Lyapunov monitor (:mod:`.monitor`), the figures (:mod:`.plots`), the gain tuning
(:mod:`.tuning`), the batched simulation of a sweep's units (:mod:`.batch`) and ``seca sweep``.

Importing it does not import SymPy: the backend generates the controller when a simulation runs.
"""
