"""The C99 backend: the expression printer (``printer.py``) and the templates of the controller, its header, the
Lyapunov monitors header and the identification experiments."""
