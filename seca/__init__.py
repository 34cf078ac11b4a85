"""seca: the ASMC-DOB controller of a self-energizing clutch actuator, derived, audited and generated as C99 and
NumPy code. The layers are the sub-packages (docs/design.md); this package itself holds only the errors."""
