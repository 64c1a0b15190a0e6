"""The node speed that bounds a quasi-static step: each node's net
displacement over the last few accepted steps, over their time.

The quasi-static step is kept below the size at which the fastest node
would travel ``alert_fraction`` of the alert distance
(:meth:`deckrun.solver.integrators.quasistatic.QuasiStatic.next_step`),
so that no pair farther apart than the alert distance closes unseen. A
node that travels must hold the step; one that goes back and forth must
not. Late in a frictionless compaction boundary nodes of deformed
particles do the latter: at N = 500 pentagons past P/E 0.15 the node that
set the bound moved 10-100x faster than its particle's centroid, 94 % of
that relative to its body's rigid motion, and its h-weighted mean velocity
over 8 steps was 3-4x below its mean over the step just taken (N = 100).
A back-and-forth of fixed amplitude a gives a one-step speed a / h, so a
bound taken from it, ``h_next <= alert_fraction * alert * h / a``, shrinks
h by a constant factor every step once a exceeds alert_fraction * alert:
the late steps of that run fell to an eighth of the load increment.

Over the window of the last ``size`` accepted steps (``solver
alert_window``), backward Euler's ``x_{k+1} = x_k + h_k v_{k+1}`` makes
the h-weighted mean of the end-of-step velocities each node's net
displacement over the window's time: a travelling node keeps its speed,
one that goes back and forth counts by its amplitude over the whole
window. A pair that does close within one step is still caught: the step
detects again with a larger alert when its motion exceeds the alert
distance (:func:`deckrun.solver.moreau_jean.newton`).

Per soft group the window holds (h s, (B, n, 2) velocities m/s) of its
last steps, for the rigid bodies (h, (nr, 3) (vx, vy, omega)); a group
whose size changed (a body softened) starts its window again.
"""

from __future__ import annotations

import numpy as np


class MotionWindow:
    """The last ``size`` accepted steps' velocities of every body, and the
    fastest node (soft) or rim point (rigid) speed they give, m/s."""

    def __init__(self, size: int):
        self.size = max(int(size), 1)
        #: per soft group: list of (h, (B, n, 2) velocities), oldest first
        self.groups: list[list] = []
        #: the rigid bodies': list of (h, (nr, 3) velocities)
        self.rigid: list = []

    def add(self, h: float, store) -> None:
        """Note the step of h s just accepted (the store's end velocities)."""
        while len(self.groups) < len(store.groups):
            self.groups.append([])
        del self.groups[len(store.groups):]
        for kept, grp in zip(self.groups, store.groups):
            self._push(kept, h, grp.v)
        self._push(self.rigid, h, store.rigid.velocity)

    def _push(self, kept: list, h: float, v: np.ndarray) -> None:
        if kept and kept[-1][1].shape != v.shape:
            kept.clear()                    # the set of bodies changed
        kept.append((float(h), np.array(v, float)))
        del kept[:-self.size]

    def speed(self, store) -> float:
        """Largest node (soft) or rim (rigid, ``|v| + |omega| R``) speed of
        the h-weighted mean velocities over the window, m/s; a body set the
        window does not hold yet (nothing added since it appeared) counts
        with its current velocity."""
        v = 0.0
        for gi, grp in enumerate(store.groups):
            if len(grp):
                vel = self._mean(self.groups[gi] if gi < len(self.groups) else [], grp.v)
                v = max(v, float(np.sqrt((vel ** 2).sum(-1)).max()))
        r = store.rigid
        if len(r):
            vel = self._mean(self.rigid, r.velocity)
            v = max(v, float((np.hypot(vel[:, 0], vel[:, 1]) + np.abs(vel[:, 2]) * r.radius).max()))
        return v

    @staticmethod
    def _mean(kept: list, current: np.ndarray) -> np.ndarray:
        if not kept or kept[-1][1].shape != current.shape:
            return current
        total = sum(h for h, _ in kept)
        if not total > 0.0:
            return current
        return sum(h * v for h, v in kept) / total

    def state(self) -> dict:
        """Plain lists and arrays for the integrator's restart state (the
        size is not kept: the integrator sets it from its settings at every
        step)."""
        return {"groups": [[[h, v] for h, v in kept] for kept in self.groups],
                "rigid": [[h, v] for h, v in self.rigid]}

    def load_state(self, state: dict | None) -> None:
        """Restore :meth:`state` (None: an empty window)."""
        self.groups, self.rigid = [], []
        if not state:
            return
        self.groups = [[(float(h), np.asarray(v, float)) for h, v in kept]
                       for kept in state.get("groups", [])]
        self.rigid = [(float(h), np.asarray(v, float)) for h, v in state.get("rigid", [])]
