"""Settings commands: units, seed, material, mesh, friction, solver,
timestep, gravity.  They store plain values on the Simulation."""

from __future__ import annotations

from dataclasses import fields

from deckrun.simulation import SolverSettings

from .registry import Command, command
from .schema import Bool, Choice, Float, Int, Keyword, Param, Schema, Str

_SOLVER_FIELDS = {f.name: f for f in fields(SolverSettings)}


def _keyword(f) -> Keyword:
    """The deck keyword of a settings field (type, bounds, default, doc from the field)."""
    meta = dict(f.metadata)
    doc = meta.pop("doc", "")
    if "choices" in meta:
        value = Choice(meta.pop("choices"))
    elif f.type in (bool, "bool"):
        value = Bool()
    elif f.type in (int, "int"):
        value = Int(**meta)
    else:
        value = Float(**meta)
    return Keyword(f.name, value, default=f.default, doc=doc)

MATERIAL_MODELS = ("linear", "neohookean", "rigid")
ELEMENTS = ("T3", "T3-ANP", "T6")


@command("units")
class Units(Command):
    """Choose the unit system (only si: m, kg, s, Pa)."""

    schema = Schema(positional=[Param("system", Choice(("si",)), doc="unit system")])
    example = "units si"
    lammps = "units si"
    lmgc90 = "none (LMGC90 is unit-less; SI by convention)"

    def run(self, args, ctx):
        ctx.sim.set_units(args.system)


@command("seed")
class Seed(Command):
    """Seed the random numbers (placement, orientations, NLGS order).

    The same seed and deck give the same run, bit for bit.
    """

    schema = Schema(positional=[Param("seed", Int(min=0), doc="non-negative integer")])
    example = "seed 2026"
    lammps = "the seed argument of create_atoms / velocity"
    lmgc90 = "numpy.random.seed in the generation script"

    def run(self, args, ctx):
        ctx.sim.set_seed(args.seed)


@command("material")
class Material(Command):
    """Define a named material: linear, neohookean or rigid, with E, nu, density.

    ``neohookean`` is the compressible plane-strain law
    ``W = mu/2 (I1 - 3) - mu ln J + lambda/2 (ln J)^2`` (LMGC90's ``neoh_``);
    ``linear`` is small-strain elasticity; ``rigid`` bodies do not deform
    (E and nu are still used for reduced pressures P/E).  Redefining a name
    replaces it.
    """

    schema = Schema(
        positional=[
            Param("name", Str(identifier=True), doc="material name, used by particles/particle"),
            Param("model", Choice(MATERIAL_MODELS), doc="constitutive model"),
        ],
        keywords=[
            Keyword("E", Float(gt=0), required=True, units="Pa", doc="Young's modulus"),
            Keyword("nu", Float(ge=0, lt=0.5), default=0.3, units="-", doc="Poisson ratio"),
            Keyword("density", Float(gt=0), default=1000.0, units="kg/m^3", doc="mass density"),
        ])
    example = "material rubber neohookean E 1.0e6 nu 0.495 density 1000"
    lammps = "pair_coeff / fix property (material parameters)"
    lmgc90 = "bulk_behav + model (ELAS/neoh_ via MatLib)"

    def check(self, args, ctx):
        ctx.defined.setdefault("material", set()).add(args.name)

    def run(self, args, ctx):
        ctx.sim.add_material(name=args.name, model=args.model, E=args.E, nu=args.nu,
                             density=args.density)


@command("mesh")
class Mesh(Command):
    """Set the reference mesh of soft particles: triangle count, element, minimum angle.

    One reference mesh per shape is made with gmsh and shared (scaled and
    rotated) by every particle of that shape.  ``T3-ANP`` (default) averages
    the volumetric term at the nodes and does not lock at nu near 0.5; ``T3``
    is the plain linear triangle the paper used; ``T6`` is quadratic with
    mean dilatation.
    """

    schema = Schema(keywords=[
        Keyword("triangles", Int(min=1), default=92, doc="target number of triangles per particle (±10%)"),
        Keyword("element", Choice(ELEMENTS), default="T3-ANP", doc="element formulation"),
        Keyword("min_angle", Float(gt=0, lt=60), default=20.0, units="deg", doc="smallest angle allowed"),
    ])
    example = "mesh triangles 92 element T3-ANP"
    lammps = "none (LAMMPS has no FEM particles)"
    lmgc90 = "buildMesh2D / lecture of a gmsh mesh, model T3xxx"

    def run(self, args, ctx):
        ctx.sim.set_mesh(triangles=args.triangles, element=args.element, min_angle=args.min_angle)


@command("friction")
class Friction(Command):
    """Set the Coulomb friction coefficients between particles and with walls."""

    schema = Schema(keywords=[
        Keyword("particle-particle", Float(ge=0), default=0.0, units="-", doc="particle-particle mu"),
        Keyword("particle-wall", Float(ge=0), default=0.0, units="-", doc="particle-wall mu"),
    ])
    example = "friction particle-particle 0.4 particle-wall 0.0"
    lammps = "pair_style gran/* ... xmu"
    lmgc90 = "tact_behav IQS_CLB / GAP_SGR_CLB fric"

    def run(self, args, ctx):
        ctx.sim.set_friction(particle_particle=args.particle_particle, particle_wall=args.particle_wall)


@command("solver")
class Solver(Command):
    """Set the contact solver (NLGS) and the time integrator.

    Nonlinear Gauss-Seidel on exact Signorini + Coulomb, convergence
    measured by LMGC90's norms. ``integrator dynamic`` is the Moreau-Jean
    theta scheme at the ``timestep`` (default: one element's shear-wave
    transit); ``integrator quasistatic`` is backward Euler whose step moves
    the walls by ``strain_step`` of the box side, hundreds of transit times;
    ``auto`` (default) runs quasi-statically while ``compress`` loads at an
    inertial number I0 <= 1e-3, dynamically otherwise (the rigid
    preparation, impacts, free flight, fast loading).
    """

    schema = Schema(positional=[Param("name", Choice(_SOLVER_FIELDS["name"].metadata["choices"]),
                                      doc="solver")],
                    keywords=[_keyword(f) for f in fields(SolverSettings) if f.name != "name"])
    example = "solver nlgs tol 1e-4 theta 0.5 integrator auto strain_step 1e-4"
    lammps = "run_style / min_style (solver choice)"
    lmgc90 = "nlgs_ExSolver('Stored_Delassus_Loops', 'Quad', tol, relax, ...), TimeEvolution theta"

    def run(self, args, ctx):
        ctx.sim.set_solver(**{f.name: getattr(args, f.name) for f in fields(SolverSettings)})


@command("timestep")
class Timestep(Command):
    """Set the time step h (s); without it the engine picks one from the stiffest body."""

    schema = Schema(positional=[Param("dt", Float(gt=0), units="s", doc="time step")])
    example = "timestep 1.0e-6"
    lammps = "timestep"
    lmgc90 = "TimeEvolution_SetTimeStep"

    def run(self, args, ctx):
        ctx.sim.set_timestep(args.dt)


@command("gravity")
class Gravity(Command):
    """Set gravity, the body force per unit mass (m/s^2); default none."""

    schema = Schema(positional=[Param("gx", Float(), units="m/s^2"), Param("gy", Float(), units="m/s^2")])
    example = "gravity 0 -9.81"
    lammps = "fix gravity"
    lmgc90 = "bulk_behav gravity"

    def run(self, args, ctx):
        ctx.sim.set_gravity(args.gx, args.gy)
