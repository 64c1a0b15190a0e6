"""Settings commands: units, seed, material, mesh, friction, solver,
timestep, gravity.  They store plain values on the Simulation."""

from __future__ import annotations

from .registry import Command, command
from .schema import Bool, Choice, Float, Int, Keyword, Param, Schema, Str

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
    """Set the contact solver (NLGS) and the time integration parameters.

    Nonlinear Gauss-Seidel on exact Signorini + Coulomb, with the
    Moreau-Jean theta scheme; convergence measured by LMGC90's norms.
    """

    schema = Schema(
        positional=[Param("name", Choice(("nlgs",)), doc="solver")],
        keywords=[
            Keyword("tol", Float(gt=0), default=1e-4, doc="NLGS convergence tolerance"),
            Keyword("theta", Float(ge=0.5, le=1.0), default=0.5, doc="Moreau-Jean theta"),
            Keyword("norm", Choice(("quad", "maxm", "qm16")), default="quad", doc="convergence norm"),
            Keyword("max_sweeps", Int(min=1), default=10000, doc="sweep cap per step (reported when hit)"),
            Keyword("check_every", Int(min=1), default=10, doc="check convergence every k sweeps"),
            Keyword("relax", Float(gt=0, le=1.0), default=1.0, doc="NLGS relaxation"),
            Keyword("newton_tol", Float(gt=0), default=1e-4,
                    doc="Newton tolerance (relative residual) on the material; 1e-3 lets area "
                        "errors of 1e-4 through at nu = 0.495 (tests/decks regression scenes)"),
            Keyword("newton_max", Int(min=1), default=20, doc="Newton iterations before the step is cut"),
            Keyword("detect_every", Int(min=1), default=1, doc="contact detection every N steps"),
            Keyword("alert", Float(gt=0), default=0.05, doc="alert distance, in mean diameters"),
            Keyword("adaptive", Bool(), default=True,
                    doc="adaptive time step: redo a failed step at h/sqrt2, grow back by sqrt2 "
                        "after 10 good steps (the first soft step after 'prepare jam' of 500 "
                        "pentagons needs it)"),
        ])
    example = "solver nlgs tol 1e-4 theta 0.5"
    lammps = "run_style / min_style (solver choice)"
    lmgc90 = "nlgs_ExSolver('Stored_Delassus_Loops', 'Quad', tol, relax, ...), TimeEvolution theta"

    def run(self, args, ctx):
        ctx.sim.set_solver(name=args.name, tol=args.tol, theta=args.theta, norm=args.norm,
                           max_sweeps=args.max_sweeps, check_every=args.check_every, relax=args.relax,
                           newton_tol=args.newton_tol, newton_max=args.newton_max,
                           detect_every=args.detect_every, alert=args.alert, adaptive=args.adaptive)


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
