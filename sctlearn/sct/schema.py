"""JSON Schema (draft 2020-12) of skill files, for editors and external validators.

The schema covers structure and types; :func:`sctlearn.sct.check_skill` adds what a schema
cannot express (expressions of ``tx, ty, tz``, state references, frames against the object
database, reachability, import flattening).
"""

from __future__ import annotations

from typing import Any

from sctlearn.kmp.nullspace import PATTERNS
from sctlearn.sct.adaptation import TRIGGERS
from sctlearn.sct.model import (
    DISTANCE_FUNCTIONS,
    FUNCTIONAL_CONSTRAINTS,
    FUNCTIONAL_MAPPINGS,
    MAX_K_ROT,
    MAX_K_TRANS,
    PROJECTIONS,
    SCHEMA_VERSION,
    TORQUE_LEVELS,
    VELOCITY_LIMIT_MODES,
)

__all__ = ["skill_schema"]

_NUM_OR_INF = {
    "anyOf": [
        {"type": "number"},
        {"type": "string", "enum": ["inf", "-inf", ".inf", "-.inf", "+inf"]},
    ]
}


def _ref(name: str) -> dict[str, str]:
    return {"$ref": f"#/$defs/{name}"}


def skill_schema() -> dict[str, Any]:
    """The JSON Schema of a skill file (a plain dict, ready for ``json.dump``)."""
    axis = {"type": "string", "pattern": "^(position|[+-]?[XYZxyz])$"}
    vec3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
    frame_map = {
        "type": "object",
        "required": ["origin_frame"],
        "additionalProperties": False,
        "properties": {
            "origin_frame": {"type": "string"},
            "axis": axis,
            "orientation_to_frame": {"type": "string"},
            "horizontal": {"type": "boolean"},
            "copy_orientation": {"type": "string"},
            "orientation": {"const": "world"},
            "align_axis": {
                "type": "object",
                "required": ["axis", "to_frame"],
                "additionalProperties": False,
                "properties": {"axis": axis, "to_frame": {"type": "string"}, "to_axis": axis},
            },
            "xyz": vec3,
            "rpy": vec3,
        },
    }
    rng = {"type": "array", "items": _NUM_OR_INF, "minItems": 2, "maxItems": 2}
    weights = {"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6}
    expr = {"anyOf": [{"type": "number"}, {"type": "string"}]}
    predicate = {
        "oneOf": [
            {
                "type": "object",
                "required": ["trigger"],
                "additionalProperties": False,
                "properties": {"trigger": {"type": "boolean"}},
            },
            {
                "type": "object",
                "required": ["timeout"],
                "additionalProperties": False,
                "properties": {"timeout": {"type": "number", "minimum": 0}},
            },
            {
                "type": "object",
                "required": ["aux_fct"],
                "additionalProperties": False,
                "properties": {
                    "aux_fct": {
                        "oneOf": [
                            {
                                "type": "object",
                                "required": ["frame", "reference", "range"],
                                "additionalProperties": False,
                                "properties": {
                                    "frame": _ref("frame"),
                                    "reference": _ref("frame"),
                                    "function": {"enum": list(DISTANCE_FUNCTIONS)},
                                    "mapping": weights,
                                    "range": rng,
                                },
                            },
                            {
                                "type": "object",
                                "required": ["wrench", "mapping", "range"],
                                "additionalProperties": False,
                                "properties": {
                                    "wrench": {"const": "EE"},
                                    "frame": _ref("frame"),
                                    "relative": {"enum": ["start_of_state", True, False]},
                                    "mapping": weights,
                                    "range": rng,
                                },
                            },
                        ]
                    }
                },
            },
        ]
    }
    #: the model-file keys a kmp constraint and a KMP input mapping share
    kmp_file = {
        "model": {"type": "string", "minLength": 1},
        "reference": _ref("frame"),
        "std_threshold": {"type": "number", "exclusiveMinimum": 0},
    }
    input_mapping = {
        "type": "object",
        "additionalProperties": False,
        "properties": {
            "mapping": {"type": "array", "items": expr, "minItems": 6, "maxItems": 6},
            "function": {"enum": list(FUNCTIONAL_MAPPINGS)},
            "frame": _ref("frame"),
            "target": _ref("frame"),
            "reference": {"enum": ["user", "local", "world"]},
            "scale": {"type": "number"},
            "gain": {"type": "number"},
            "deadzone": {"type": "number", "minimum": 0, "exclusiveMaximum": 1},
            "distance_scaling": {
                "type": "object",
                "required": ["reference", "distance", "scale"],
                "additionalProperties": False,
                "properties": {
                    "reference": _ref("frame"),
                    "distance": rng,
                    "scale": {
                        "type": "array",
                        "items": {"type": "number", "minimum": 0},
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
            },
            "kmp": {
                "type": "object",
                "required": ["model"],
                "additionalProperties": False,
                "properties": {
                    **kmp_file,
                    "lambda_min": {"type": "number", "minimum": 0, "maximum": 1},
                },
            },
        },
        "anyOf": [{"required": ["mapping"]}, {"required": ["function"]}],
    }
    dof_entry = {"anyOf": [{"const": "x"}, {"type": "number"}, rng]}
    kwarg = {
        "anyOf": [
            {"type": "number"},
            {"type": "string"},
            {"type": "array", "items": _NUM_OR_INF},
            frame_map,
            {
                "type": "object",
                "required": ["attribute"],
                "additionalProperties": False,
                "properties": {"attribute": {"type": "string"}},
            },
        ]
    }
    active_constraint = {
        "oneOf": [
            {
                "type": "object",
                "required": ["mapping"],
                "additionalProperties": False,
                "properties": {
                    "mapping": {"type": "array", "items": dof_entry, "minItems": 6, "maxItems": 6},
                    "reference": _ref("frame"),
                    "frame": _ref("frame"),
                },
            },
            {
                "type": "object",
                "required": ["explicit_model"],
                "additionalProperties": False,
                "properties": {
                    "explicit_model": {
                        "type": "object",
                        "required": ["name"],
                        "additionalProperties": False,
                        "properties": {
                            "name": {"type": "string"},
                            "frame": _ref("frame"),
                            "projection": {"enum": list(PROJECTIONS)},
                            "reference": _ref("frame"),
                            "kwargs": {"type": "object", "additionalProperties": kwarg},
                        },
                    }
                },
            },
            {
                "type": "object",
                "required": ["kmp"],
                "additionalProperties": False,
                "properties": {
                    "kmp": {
                        "type": "object",
                        "required": ["model"],
                        "additionalProperties": False,
                        "properties": {**kmp_file, "frame": _ref("frame")},
                    }
                },
            },
            {
                "type": "object",
                "required": ["function", "target"],
                "additionalProperties": False,
                "properties": {
                    "function": {"enum": list(FUNCTIONAL_CONSTRAINTS)},
                    "frame": _ref("frame"),
                    "target": _ref("frame"),
                    "distance": rng,
                    "angle": {
                        "type": "array",
                        "items": {"type": "number"},
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
            },
        ]
    }
    parameters = {
        "type": "object",
        "properties": {
            "k_trans": {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_K_TRANS},
            "k_rot": {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_K_ROT},
            "interpolator_transition_threshold": {
                "anyOf": [{"type": "number", "minimum": 0}, {"type": "null"}, _NUM_OR_INF]
            },
            "torque_safety_level": {"enum": list(TORQUE_LEVELS)},
            "velocity_limit_mode": {"enum": list(VELOCITY_LIMIT_MODES)},
            "EE_config": {
                "type": "object",
                "required": ["entity", "config_name"],
                "additionalProperties": False,
                "properties": {"entity": {"type": "string"}, "config_name": {"type": "string"}},
            },
            "max_force": {
                "type": "object",
                "additionalProperties": False,
                "properties": {ax: rng for ax in ("x", "y", "z")},
            },
        },
    }
    transition = {
        "type": "object",
        "required": ["to", "predicates"],
        "additionalProperties": False,
        "properties": {
            "to": {"type": "string"},
            "from": {"anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}]},
            "predicates": {"type": "array", "items": predicate, "minItems": 1},
        },
    }
    state = {
        "type": ["object", "null"],
        "additionalProperties": False,
        "properties": {
            "description": {"type": "string"},
            "parameters": _ref("parameters"),
            "input_mapping": {"type": ["array", "null"], "items": _ref("input_mapping")},
            "active_constraints": {"type": ["array", "null"], "items": _ref("active_constraint")},
            "transitions": {"type": ["array", "null"], "items": _ref("transition")},
            "adaptation": {
                "anyOf": [
                    {"const": True},
                    {
                        "type": "object",
                        "additionalProperties": False,
                        "properties": {
                            "trigger": {"enum": list(TRIGGERS)},
                            "hold": {"type": "number", "exclusiveMinimum": 0},
                            "pattern": {"enum": sorted(PATTERNS)},
                            "decorrelate": {"type": "boolean"},
                        },
                    },
                ]
            },
            "import_state": {
                "anyOf": [
                    {"type": "string"},
                    {
                        "type": "object",
                        "required": ["skill", "state"],
                        "additionalProperties": False,
                        "properties": {"skill": {"type": "string"}, "state": {"type": "string"}},
                    },
                ]
            },
            "import_skill": {
                "anyOf": [
                    {"type": "string"},
                    {
                        "type": "object",
                        "required": ["skill"],
                        "additionalProperties": False,
                        "properties": {
                            "skill": {"type": "string"},
                            "entities": {
                                "type": "object",
                                "additionalProperties": {"type": "string"},
                            },
                        },
                    },
                ]
            },
        },
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "sctlearn-skill.schema.json",
        "title": "sctlearn Shared Control Template skill",
        "description": "Skill file of sctlearn (docs/skills.md; thesis listings 4.1-4.5).",
        "type": "object",
        "required": ["states"],
        "additionalProperties": False,
        "properties": {
            "schema_version": {"const": SCHEMA_VERSION},
            "name": {"type": "string"},
            "task": {"type": "string", "minLength": 1},
            "description": {"type": "string"},
            "entities": {
                "type": "object",
                "additionalProperties": {
                    "type": ["object", "null"],
                    "additionalProperties": False,
                    "properties": {"class": {"type": "string"}, "attached": {"type": "boolean"}},
                },
            },
            "parameters": _ref("parameters"),
            "start": {"type": "string"},
            "correction": {
                "type": "object",
                "additionalProperties": False,
                "properties": {
                    "entity": {"type": "string"},
                    "mapping": {"type": "array", "items": expr, "minItems": 6, "maxItems": 6},
                },
            },
            "states": {
                "type": "object",
                "minProperties": 1,
                "propertyNames": {"not": {"const": "exit"}},
                "additionalProperties": _ref("state"),
            },
        },
        "$defs": {
            "frame": {"anyOf": [{"type": "string"}, frame_map]},
            "parameters": parameters,
            "input_mapping": input_mapping,
            "active_constraint": active_constraint,
            "transition": transition,
            "state": state,
        },
    }
