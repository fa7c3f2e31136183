"""Skill files: YAML → dataclasses, hierarchical import flattening (§4.4.3), validation.

The format is the one of ``SPEC.md`` ("SCT skill files"), after thesis listings 4.1–4.5. Loading
runs in three passes, each recording path-qualified issues (``states.approach.transitions[0].to:
unknown state 'pul'``):

1. **parse** every field of the file into the dataclasses (types, ranges, expressions);
2. **flatten** ``import_state`` / ``import_skill`` exactly as §4.4.3 (see :func:`flatten rules
   <sctlearn.sct.flatten._Loader.flatten>`), resolving transition targets;
3. **check** the flattened machine: reachability from ``start``, a path to ``exit`` from every
   state, frames / entities / object-database configs, constraint models and their keyword
   arguments, and (as warnings) transition pairs A→B, B→A that can hold at once (§4.4.2).

This module re-exports the public names of the modules that implement the passes:

* :mod:`sctlearn.sct.model` — the dataclasses and the format's vocabulary (constants);
* :mod:`sctlearn.sct.parse` — pass 1, and :func:`resolve_skill_path`;
* :mod:`sctlearn.sct.flatten` — pass 2 (the flattening rules of §4.4.3 are listed there);
* :mod:`sctlearn.sct.validate` — pass 3, :func:`check_skill` and :func:`load_skill`.
"""

from __future__ import annotations

from sctlearn.sct import model as _model
from sctlearn.sct.model import *  # noqa: F403 - the re-export is this module's purpose
from sctlearn.sct.parse import resolve_skill_path
from sctlearn.sct.validate import check_skill, load_skill, model_kwargs_names

__all__ = [*_model.__all__, "load_skill", "check_skill", "resolve_skill_path", "model_kwargs_names"]
