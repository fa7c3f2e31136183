"""Constraint fitting (thesis §6.3.3): closed-form initialisation, CMA-ES with restarts, ranking."""
