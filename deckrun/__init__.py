"""deckrun: input-deck driven simulator of soft-particle assemblies.

Finite elements for deformable particles coupled with non-smooth contact
dynamics (Moreau-Jean time stepping, exact Signorini + Coulomb).
"""

__version__ = "0.1.0"
