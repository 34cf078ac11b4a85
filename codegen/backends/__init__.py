"""The code generation backends, one folder each (as SymForce lays them out): its expression printer and its
templates. ``c/`` C99, ``numpy/`` NumPy, ``build/`` the C build files (CMake, make)."""
