"""Ranking of fitted models within each class (Table 6.1) and the suggested model (§6.5).

Costs of surfaces (eq. 6.2) and volumes (eq. 6.3) are never compared with each other. Within
a class, rows are sorted by cost. The *suggested* model goes beyond the thesis, which leaves
the choice to the designer (§6.5 asks for a DoF-aware criterion): among the models whose cost
is within a tolerance of the best,

    cost ≤ best · (1 + rel_tol) + abs_tol,

it picks the most constrained one — fewest free DoFs (translational + rotational), then fewest
geometric parameters, then the lowest cost. So a drawer pull whose plane costs 1.6 mm and whose
prismatic costs 8 mm (orientation noise counts in eq. 6.1) is suggested as prismatic, while a
motion that sweeps a plane makes every line-like model cost centimetres and keeps the plane.
Volumes all leave (3, 3) DoFs, so there the fewest parameters wins (cone/cylinder over the
funnel that contains both) and then the cost.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["SURFACE_TOL", "VOLUME_TOL", "suggest", "sort_rows"]

#: (abs_tol, rel_tol) of the suggestion rule for surfaces: 1 cm of eq. 6.1 distance
#: (= 1 cm, or 2.9° at α = 0.2) plus half the best cost.
SURFACE_TOL = (0.01, 0.5)
#: (abs_tol, rel_tol) for volumes, whose costs are dominated by β·volume (smaller numbers).
VOLUME_TOL = (0.001, 0.25)


def sort_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows ``{"model", "cost", ...}`` sorted by cost (ties by name)."""
    return sorted(rows, key=lambda r: (r["cost"], r["model"]))


def suggest(rows: Sequence[dict[str, Any]], abs_tol: float, rel_tol: float) -> str | None:
    """Name of the suggested model among ``rows`` (each with ``model``, ``cost``, ``dofs``,
    ``n_params``), or None when there are no rows. See the module docstring for the rule."""
    if not rows:
        return None
    best = min(r["cost"] for r in rows)
    limit = best * (1.0 + rel_tol) + abs_tol
    ok = [r for r in rows if r["cost"] <= limit]
    choice = min(ok, key=lambda r: (sum(r["dofs"]), r["n_params"], r["cost"], r["model"]))
    return str(choice["model"])
