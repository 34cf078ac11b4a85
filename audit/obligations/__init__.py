"""The audit's obligations: one per derivation step and proof condition of the paper, each a check that fails.

An obligation (:mod:`.base`) has an id, the paper's equation numbers, a kind and a check. The check re-derives its
relation from the model and compares it with the premise the generated code uses (:mod:`seca.audit.premises`);
where the relation is an inequality it is proved for all reals with z3 (:mod:`seca.audit.proofs`); where it
depends on numbers it is evaluated on the hardware. Kinds:

- ``identity``: an equality of expressions, shown by simplification to zero;
- ``inequality``: a real inequality, proved for all reals (z3), with the hypotheses stated;
- ``limit``: a singular-perturbation limit (A1, A2) and its stability;
- ``numeric``: a check on the hardware's numbers (with any estimate labelled as such);
- ``units``: dimensional consistency.

One module per family, each naming its equations:

- :mod:`.base`            Obligation, Verdict, AuditContext, the identity verdict;
- :mod:`.generated_step`  route A: the generated step read back as continuous-time expressions, (21)-(47);
- :mod:`.model`           section II: the model and its reduction, (1)-(19d), A1, A2;
- :mod:`.theorem1`        the error system, the closed loop and Theorem 1, (21)-(37);
- :mod:`.estimators`      the projection, mu_hat and the DOB, (25), (30)-(33), (39)-(47);
- :mod:`.composite`       Theorem 1 for the composite adaptation, (34)-(37), (46);
- :mod:`.theorem2`        Theorem 2, (48)-(57);
- :mod:`.units`           dimensional consistency, (14)-(47);
- :mod:`.registry`        every obligation in order, what is not proved, and ``run``.
"""
