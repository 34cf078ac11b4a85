"""The ground floor: what touches the outside world — text shown on a terminal, escaping for every generated
language, regular-file reads, seca's private folders, output folders, source digests, versions."""
