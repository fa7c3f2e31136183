"""A ``/tf`` tree: time-stamped ``child2parent`` edges and chain resolution between frames.

Each child frame has one parent (the tf rule). :meth:`TfTree.lookup` composes the edges on
the path ``source → common ancestor → target`` at requested times, interpolating dynamic
edges (linear position, slerp rotation; held constant outside their time range) and using
static edges (``/tf_static``) as constants.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import FrameError

__all__ = ["TfEdge", "TfTree", "EE_NAME_HINTS", "suggest_ee_frame"]

#: Name parts (letters only) that mark an end-effector frame: ``tool0``, ``panda_hand``,
#: ``ee_link``, ``tcp``, ``end_effector`` (but not ``drawer_handle``).
EE_NAME_HINTS = ("tool", "tcp", "ee", "eef", "effector", "gripper", "hand", "flange", "grasp")


@dataclass
class TfEdge:
    """Transforms ``child2parent`` at times ``t`` (``(M,)`` s, sorted) as ``(M, 4, 4)``."""

    parent: str
    child: str
    t: NDArray[np.float64]
    H: NDArray[np.float64]
    static: bool = False

    def at(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """``child2parent`` at times ``t`` ``(N,)`` → ``(N, 4, 4)``."""
        n = t.shape[0]
        if self.static or self.t.shape[0] == 1:
            return np.broadcast_to(self.H[-1], (n, 4, 4)).copy()
        idx = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.shape[0] - 2)
        dt = self.t[idx + 1] - self.t[idx]
        s = np.clip((t - self.t[idx]) / np.where(dt > 0, dt, 1.0), 0.0, 1.0)
        return se3.interpolate(self.H[idx], self.H[idx + 1], s)


class TfTree:
    """Frames connected by ``child2parent`` edges.

    Parameters
    ----------
    edges : list of TfEdge
    """

    def __init__(self, edges: list[TfEdge] | None = None) -> None:
        self.edges: dict[str, TfEdge] = {}
        self.notes: list[str] = []
        for e in edges or []:
            self.add(e)

    def add(self, edge: TfEdge) -> None:
        old = self.edges.get(edge.child)
        if old is not None and old.parent != edge.parent:
            self.notes.append(
                f"/tf: frame {edge.child!r} has two parents ({old.parent!r}, {edge.parent!r}); "
                f"kept {old.parent!r}"
            )
            return
        self.edges[edge.child] = edge

    @classmethod
    def from_rows(
        cls,
        parent: npt.ArrayLike,
        child: npt.ArrayLike,
        t: npt.ArrayLike,
        H: npt.ArrayLike,
        static: npt.ArrayLike,
    ) -> TfTree:
        """Group flat transform samples into edges (sorted by time, duplicates dropped)."""
        parent = np.asarray(parent, dtype=object)
        child = np.asarray(child, dtype=object)
        t = np.asarray(t, dtype=np.float64)
        H = np.asarray(H, dtype=np.float64)
        static = np.asarray(static, dtype=bool)
        tree = cls()
        if t.shape[0] == 0:
            return tree
        keys = np.char.add(np.char.add(parent.astype(str), "\x00"), child.astype(str))
        for key in dict.fromkeys(keys.tolist()):
            sel = np.flatnonzero(keys == key)
            order = sel[np.argsort(t[sel], kind="stable")]
            ts = t[order]
            keep = np.concatenate([[True], np.diff(ts) > 0])
            order = order[keep]
            tree.add(
                TfEdge(
                    str(parent[order[0]]),
                    str(child[order[0]]),
                    t[order],
                    H[order],
                    bool(static[order].all()),
                )
            )
        return tree

    # ------------------------------------------------------------------ structure
    @property
    def frames(self) -> set[str]:
        out = set(self.edges)
        out.update(e.parent for e in self.edges.values())
        return out

    def ancestors(self, frame: str) -> list[str]:
        """``[frame, parent, grandparent, ..., root]``."""
        chain = [frame]
        seen = {frame}
        while chain[-1] in self.edges:
            p = self.edges[chain[-1]].parent
            if p in seen:  # cycle guard (invalid tf)
                break
            chain.append(p)
            seen.add(p)
        return chain

    def root(self, frame: str) -> str:
        return self.ancestors(frame)[-1]

    def _require(self, frame: str, other: str) -> None:
        if frame not in self.frames:
            known = ", ".join(sorted(self.frames)) or "none"
            raise FrameError(
                f"/tf: frame {frame!r} does not appear in the tf tree, so {other!r} cannot "
                f"reach it (missing link to {frame!r}; frames: {known})"
            )

    def chain(self, source: str, target: str) -> list[str]:
        """Child frames of the edges on the path ``source → target`` (FrameError if none)."""
        self._require(source, target)
        self._require(target, source)
        up, down = self.ancestors(source), self.ancestors(target)
        common = next((f for f in up if f in set(down)), None)
        if common is None:
            raise FrameError(
                f"/tf: no path from {source!r} to {target!r}: missing link between "
                f"{up[-1]!r} (root of {source!r}) and {down[-1]!r} (root of {target!r})"
            )
        return up[: up.index(common)] + down[: down.index(common)]

    # ------------------------------------------------------------------ lookup
    def lookup(self, source: str, target: str, t: npt.ArrayLike) -> NDArray[np.float64]:
        """``source2target`` at times ``t`` ``(N,)`` → ``(N, 4, 4)``.

        Raises
        ------
        FrameError
            When a frame is unknown or the two frames lie in separate trees (the message
            names the roots between which a link is missing).
        """
        t_arr = np.atleast_1d(np.asarray(t, dtype=np.float64))
        n = t_arr.shape[0]
        if source == target:
            return se3.identity(n)
        self._require(source, target)
        self._require(target, source)
        up = self.ancestors(source)
        down = self.ancestors(target)
        common = next((f for f in up if f in set(down)), None)
        if common is None:
            raise FrameError(
                f"/tf: no path from {source!r} to {target!r}: missing link between "
                f"{up[-1]!r} (root of {source!r}) and {down[-1]!r} (root of {target!r})"
            )
        H = se3.identity(n)
        for f in up[: up.index(common)]:  # source → common: child2parent
            H = se3.compose(H, self.edges[f].at(t_arr))
        for f in reversed(down[: down.index(common)]):  # common → target: parent2child
            H = se3.compose(H, se3.inv(self.edges[f].at(t_arr)))
        return H


def _name_parts(frame: str) -> list[str]:
    return [w for w in re.split(r"[^a-z]+", frame.lower()) if w]


def suggest_ee_frame(tree: TfTree) -> tuple[str | None, list[str]]:
    """The ``/tf`` frame most likely to be the end-effector, for the ``--frame`` hint.

    Candidates are the leaves of the tree (frames with no child) that move (a dynamic edge
    on their chain to the root). Among them the frame named like an end-effector
    (:data:`EE_NAME_HINTS`, e.g. ``tool0``, ``panda_hand``) wins if it is the only one; else
    the only leaf with the longest chain (an arm's tool sits deeper than an object under the
    world frame).

    Returns
    -------
    frame : str or None
        The suggestion, or None when the candidates give no single answer.
    candidates : list of str
        The moving leaves, sorted (what to choose from when ``frame`` is None).
    """
    parents = {e.parent for e in tree.edges.values()}
    leaves = sorted(c for c in tree.edges if c not in parents)

    def moves(frame: str) -> bool:
        return any(not tree.edges[f].static for f in tree.ancestors(frame)[:-1])

    moving = [f for f in leaves if moves(f)]
    named = [f for f in moving if any(p in EE_NAME_HINTS for p in _name_parts(f))]
    if len(named) == 1:
        return named[0], moving
    pool = named or moving
    if not pool:
        return None, moving
    depth = {f: len(tree.ancestors(f)) for f in pool}
    deepest = [f for f in pool if depth[f] == max(depth.values())]
    return (deepest[0] if len(deepest) == 1 else None), moving
