"""Shared Control Template engine: skill files, object database, runtime (thesis Chapter 4).

Public API (see ``docs/skills.md``):

* :func:`load_skill` / :func:`check_skill` — load, flatten (§4.4.3) and validate a skill file;
* :class:`ObjectDatabase`, :class:`WorldModel`, :class:`Instance` — object classes and instances;
* :class:`SkillInstance` with :meth:`~SkillInstance.step` → :class:`StepResult`, fed with a
  :class:`RobotStatus` — the runtime of §4.5;
* :func:`skill_schema` — JSON Schema of skill files; :func:`library_dir` — bundled ``library/``.
"""

from sctlearn.sct.odb import Instance, ObjectClass, ObjectDatabase, WorldModel, library_dir
from sctlearn.sct.runtime import RobotStatus, SkillInstance, StepResult
from sctlearn.sct.skill import (
    ActiveConstraint,
    EntitySpec,
    InputMapping,
    Predicate,
    Skill,
    State,
    Transition,
    check_skill,
    load_skill,
    resolve_skill_path,
)

__all__ = [
    "ActiveConstraint",
    "EntitySpec",
    "InputMapping",
    "Instance",
    "ObjectClass",
    "ObjectDatabase",
    "Predicate",
    "RobotStatus",
    "Skill",
    "SkillInstance",
    "State",
    "StepResult",
    "Transition",
    "WorldModel",
    "check_skill",
    "library_dir",
    "load_skill",
    "resolve_skill_path",
    "skill_schema",
]


def skill_schema() -> dict:
    """JSON Schema (draft 2020-12) of skill files, for editors (``sctlearn schema``)."""
    from sctlearn.sct.schema import skill_schema as _s

    return _s()
