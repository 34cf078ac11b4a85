"""Symbolic derivation of the SECA model and the ASMC-DOB design (sympy).

One concept per module, each citing the paper's equation numbers:

- :mod:`.symbols`     the model's symbols with their assumptions;
- :mod:`.full_model`  the full model (1)-(10);
- :mod:`.reduction`   the reduction under A1-A3 to the static relations (11)-(16b) and the reduced model (18)-(19);
- :mod:`.friction_estimate`  mu from r (inverse of (25)) and the mu-hat rate (39)-(44);
- :mod:`.engagement`  the desired motor angle for a desired normal force, free stroke included;
- :mod:`.time_scales` the A1/A2 time-scale separation;
- :mod:`.gains`       the controller gains and their default formulas;
- :mod:`.law`         the continuous-time control law (20)-(34), (46): error system, law, V, adaptation rates;
- :mod:`.discretization`  the ZOH of the first-order filters and the DOB's sample-level alignment;
- :mod:`.safety`      the safety layer's limits;
- :mod:`.controller`  the discrete-time step's stages and its re-acquisition;
- :mod:`.lyapunov`    the proofs' Lyapunov functions V (34), W (50) as monitors;
- :mod:`.constants`   the derived constants of the generated step;
- :mod:`.exports`     the registry of every relation that reaches generated code;
- :mod:`.evaluation`  numeric evaluation of derived expressions at a hardware's values;
- :mod:`.defaults`    the hardware file with the gains' defaults filled in;
- :mod:`.cache`       the derivation cache.
"""
