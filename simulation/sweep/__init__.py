"""`seca sweep`: the Monte Carlo over production tolerances of the plant (1)-(10), one concept per module.

:mod:`.file` (the sweep file, each unit's draw), :mod:`.identity` (the chunking, what chunks depend on),
:mod:`.store` (the output folder: Parquet chunks, the manifest, resume), :mod:`.cluster` (Dask), :mod:`.progress`
(the progress line), :mod:`.run` (the chunks on the cluster), :mod:`.summary` (yield, percentiles, sensitivity),
:mod:`.sobol` (a Saltelli design, Sobol indices), :mod:`.report` (report.md/.html, figures) and :mod:`.export`
(one unit's files, to rerun it alone). The units' batched simulation is :mod:`seca.simulation.batch`.
"""
