"""The hardware file: its keys and units, the quantity grammar, parsing of the given values and the per-key rules
(the gains' defaults are derived in :mod:`seca.derivation.defaults`)."""
