"""Settings of the engine's time integrators and contact solver (one dataclass).

The deck's ``solver`` command and :class:`deckrun.simulation.Simulation`
fill it; the engine and the integrators only read it.
"""

from __future__ import annotations

from dataclasses import dataclass

from deckrun.solver.nlgs import NORMS


@dataclass
class SolverSettings:
    """Settings of the time stepper and the contact solver.

    theta : Moreau-Jean parameter in [0.5, 1].
    tol : NLGS tolerance on ``norm`` ("Quad", "Maxm", "QM/16").
    max_sweeps : NLGS sweep cap per solve (hits are reported in the stats).
    check_every : sweeps between convergence checks.
    relax : NLGS relaxation omega in (0, 2).
    newton_tol, newton_max : soft-body Newton relative residual tolerance
        and iteration cap.
    detect_every : steps between detections (only 1 is supported).
    alert : detection alert distance, m (None: 0.05 x the smallest
        particle diameter).
    adaptive : redo a failed step at h / sqrt 2, grow h by sqrt 2 after
        ``grow_after`` good steps up to the requested h; ``h_min`` (s)
        stops the cutting (default requested h / 1000).
    cap_is_failure : with ``adaptive``, a sweep-cap hit also cuts the step.
    scramble, seed : shuffle the contact order every sweep (seeded).
    max_overlap : a detected penetration deeper than this fraction of the
        smaller particle diameter raises NumericalFailure naming the pair
        (the exact Signorini condition would remove it within one step at a
        speed overlap / (theta h)).
    recovery_speed : m/s or None; when set, penetrations are removed at
        most at this speed (gap term clipped to -recovery_speed), a gentle
        separation of initially overlapping particles.
    integrator : name of the time integrator (:mod:`deckrun.solver.integrator`
        registry): "moreau_jean" (dynamics) or "quasistatic" (backward Euler
        whose step is a load increment; theta is 1 whatever ``theta`` says).
    """

    theta: float = 0.5
    tol: float = 1e-4
    norm: str = "Quad"
    max_sweeps: int = 2000
    check_every: int = 10
    relax: float = 1.0
    newton_tol: float = 1e-4
    newton_max: int = 20
    detect_every: int = 1
    alert: float | None = None
    adaptive: bool = False
    grow_after: int = 10
    h_min: float | None = None
    cap_is_failure: bool = True
    scramble: bool = True
    seed: int = 2026
    max_overlap: float = 0.02
    recovery_speed: float | None = None
    integrator: str = "moreau_jean"

    def validate(self):
        if not 0.5 <= self.theta <= 1.0:
            raise ValueError(f"theta must be in [0.5, 1], got {self.theta}")
        if self.norm not in NORMS:
            raise ValueError(f"norm must be one of {', '.join(NORMS)}, got {self.norm!r}")
        if not 0.0 < self.relax < 2.0:
            raise ValueError(f"relax must be in (0, 2), got {self.relax}")
        if self.tol <= 0 or self.max_sweeps < 1 or self.check_every < 1 or self.newton_max < 1:
            raise ValueError("tol > 0, max_sweeps >= 1, check_every >= 1, newton_max >= 1 needed")
        from deckrun.solver.integrator import integrator_names
        if self.integrator not in integrator_names():
            raise ValueError(f"integrator must be one of {', '.join(integrator_names())}, "
                             f"got {self.integrator!r}")
        if self.detect_every != 1:
            raise ValueError("detect_every other than 1 is not supported yet")
