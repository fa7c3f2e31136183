"""Collector of path-qualified validation issues (errors and warnings) of skill files."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Issue", "Issues"]


@dataclass(frozen=True)
class Issue:
    """One problem: ``path`` is a dotted location such as ``states.approach.transitions[0].to``."""

    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message

    def to_dict(self) -> dict[str, str]:
        return {"path": self.path, "message": self.message}


@dataclass
class Issues:
    """Errors and warnings gathered while loading or validating a skill."""

    errors: list[Issue] = field(default_factory=list)
    warnings: list[Issue] = field(default_factory=list)

    def error(self, path: str, message: str) -> None:
        issue = Issue(path, message)
        if issue not in self.errors:
            self.errors.append(issue)

    def warn(self, path: str, message: str) -> None:
        issue = Issue(path, message)
        if issue not in self.warnings:
            self.warnings.append(issue)

    def __bool__(self) -> bool:  # true when there are errors
        return bool(self.errors)
