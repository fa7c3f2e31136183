"""Fuzz tests: seeded mutations of the bundled inputs must give typed errors only.

``SCTLEARN_FUZZ_CASES`` sets the cases per input kind (the default suite runs a small seeded
budget; the documented slow run uses 10 000). Helpers live in ``mutate.py``.
"""
