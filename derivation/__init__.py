"""Symbolic derivation of the SECA model and the ASMC-DOB design (sympy).

One concept per module, each citing the paper's equation numbers:

- :mod:`.symbols`     the model's symbols with their assumptions;
- :mod:`.full_model`  the full model (1)-(10);
- :mod:`.reduction`   the reduction under A1-A3 to the static relations (11)-(16b) and the reduced model (18)-(19);
- :mod:`.friction_estimate`  mu from r (inverse of (25)) and the mu-hat rate (39)-(44);
- :mod:`.engagement`  the desired motor angle for a desired normal force, free stroke included;
- :mod:`.exports`     the registry of every relation that reaches generated code.
"""
