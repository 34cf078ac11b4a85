"""The command line, on top of every layer: one module per command, parsed by :mod:`.parser`, run by :mod:`.main`."""
