"""The audit: every derivation step and proof of the paper as an executable check (obligations), the printed
equations as transcribed and their comparison with the derivation, and the runner behind `seca audit`.

- :mod:`.obligations`  the proof obligations, each with its equations, kind and verdict;
- :mod:`.premises`     the premises the obligations check;
- :mod:`.proofs`       z3 proofs of the inequalities, for all reals;
- :mod:`.singular_perturbation`  the trajectory check that the full model converges to the reduced one;
- :mod:`.printed`      the paper's equations as printed; :mod:`.print_vs_derivation` their comparison;
- :mod:`.runner`       ``run_audit`` / ``audit_file`` and the JSON form.

The audit stands above the derivation (it imports :mod:`seca.derivation`, never the other way round); importing
this package does not import SymPy (the runner imports the obligations when an audit runs).
"""

from .runner import AuditResult, as_json, audit_file, dumps, run_audit

__all__ = ["AuditResult", "as_json", "audit_file", "dumps", "run_audit"]
