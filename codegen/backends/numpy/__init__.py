"""The NumPy backend: the expression printer (``printer.py``) and the template of ``numpy/seca_controller.py``."""
