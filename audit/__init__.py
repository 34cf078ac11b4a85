"""The audit: every derivation step and proof of the paper as an executable check (obligations), the printed
equations as transcribed and their comparison with the derivation, and the runner behind `seca audit`.

- :mod:`.obligations`  the proof obligations, one module per family, each with its equations, kind and verdict;
- :mod:`.premises`     the premises the obligations check;
- :mod:`.independent`  route B: the derivations from the full model that share no code with the generated side;
- :mod:`.proofs`       z3 proofs of the inequalities, for all reals;
- :mod:`.singular_perturbation`  the trajectory check that the full model converges to the reduced one;
- :mod:`.printed`      the paper's equations as printed; :mod:`.print_vs_derivation` their comparison;
- :mod:`.latex`        the LaTeX a reader writes for a symbol name (the comparison's and the report's);
- :mod:`.rules`        the cross-key rules of the hardware file, checked before anything is generated;
- :mod:`.runner`       ``run_audit`` / ``audit_file`` and the JSON form.

The audit stands above the derivation (it imports :mod:`seca.derivation`, never the other way round). This
package holds no names of its own: callers import from the module that defines them.
"""
