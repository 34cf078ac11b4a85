"""The simulator beside the pipeline: the full-order plant (:mod:`.plant`), the experiments and their metrics
(:mod:`.simulate`), the generated controller as a backend (:mod:`.backends`, loading only code seca generated into
its own private cache), the Lyapunov monitor (:mod:`.monitor`) and the figures (:mod:`.plots`).

Importing it does not import SymPy: the backend generates the controller when a simulation runs.
"""
