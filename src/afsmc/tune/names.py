"""Names the tuning's command line offers, kept free of heavy imports (``afsmc --help``
reads them before anything else is imported)."""

#: Optuna samplers a tuning may use: TPE, or CMA-ES (both through Optuna).
SAMPLERS = ("tpe", "cmaes")
