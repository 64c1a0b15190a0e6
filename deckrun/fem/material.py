"""Constitutive laws of a deformable particle (2D, plane strain, SI units).

Every law is written as an energy density per unit reference volume split
into a shear part ``W_mu(F)`` and a volumetric part ``U(J)`` carrying the
first Lamé constant, ``W = W_mu(F) + U(J)``.  The split is what the element
formulations act on: ``T3-ANP`` averages ``J`` of ``U`` over the nodes and
``T6`` (P2/P0) over the element, while ``W_mu`` is evaluated pointwise.

``neohookean`` (compressible, the same W as LMGC90 MatLib ``neoh_``)::

    W_mu = mu/2 (I1 - 3) - mu ln J,   I1 = tr(F^T F) + 1   (C33 = 1)
    U    = lam/2 (ln J)^2

``linear`` (small strain, not objective under large rotations)::

    W_mu = mu eps:eps,  eps = sym(grad u)  (eps33 = 0)
    U    = lam/2 (J - 1)^2 with the linearised J = 1 + div u

``rigid`` bodies have no strain energy; only their density is used.
"""

from __future__ import annotations

from dataclasses import dataclass

MODELS = ("linear", "neohookean", "rigid")

# integer codes the numba kernels use for the law
MODEL_CODE = {"linear": 0, "neohookean": 1}


@dataclass(frozen=True)
class Material:
    """Isotropic elastic material.

    Parameters
    ----------
    model : str
        ``"linear"``, ``"neohookean"`` or ``"rigid"``.
    E : float
        Young's modulus, Pa (> 0).
    nu : float
        Poisson's ratio, in [0, 0.5) (0.5 itself is incompressible and has
        no finite first Lamé constant).
    density : float
        Mass density, kg/m^3 (> 0); masses are per unit thickness (kg/m).
    """

    model: str
    E: float
    nu: float
    density: float

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(
                f"material model {self.model!r} is not one of {', '.join(MODELS)}")
        if not (self.E > 0.0):
            raise ValueError(f"Young's modulus E must be > 0 (got {self.E!r})")
        if not (0.0 <= self.nu < 0.5):
            raise ValueError(
                f"Poisson's ratio nu must be in [0, 0.5) (got {self.nu!r}); "
                "use nu = 0.499 or 0.4999 for near-incompressibility")
        if not (self.density > 0.0):
            raise ValueError(f"density must be > 0 kg/m^3 (got {self.density!r})")

    @property
    def mu(self) -> float:
        """Shear modulus mu = E / (2 (1 + nu)), Pa."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def lam(self) -> float:
        """First Lamé constant lambda = E nu / ((1 + nu)(1 - 2 nu)), Pa (plane strain)."""
        return self.E * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu))

    @property
    def code(self) -> int:
        """Integer law code for the kernels (0 linear, 1 neo-Hookean)."""
        if self.model == "rigid":
            raise ValueError("a rigid material has no strain energy or internal force")
        return MODEL_CODE[self.model]
