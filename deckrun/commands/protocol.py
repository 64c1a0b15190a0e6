"""The compaction protocol and running: prepare, compress, run."""

from __future__ import annotations

from deckrun.driver.protocol import JAM_ANDERSON, JAM_INERTIAL_TOL, JAM_SETTLE_STEPS
from deckrun.simulation import THERMO_KEYWORDS, Condition
from .registry import Command, command
from .schema import Choice, Expr, Float, Int, Keyword, Param, Schema


@command("prepare")
class Prepare(Command):
    """Jam the packing: rigid isotropic compaction under wall stress S.

    The particles are rigid while the four walls push with stress S until the
    packing is jammed (kinetic energy and wall motion below thresholds); L0
    and phi_0 are recorded, then the particles become soft. A soft disk is
    jammed as the rigid polygon of its mesh boundary, the shape it softens
    into, so that the jammed contacts stay closed when it does.
    """

    schema = Schema(
        positional=[Param("method", Choice(("jam",)), doc="preparation method")],
        keywords=[
            Keyword("stress", Float(gt=0), required=True, units="Pa", doc="confining wall stress sigma_0"),
            Keyword("max_steps", Int(min=1), default=200000, doc="give up (NumericalFailure) after this"),
            Keyword("ke_tol", Float(gt=0), default=1e-6,
                    doc="jammed when the translational kinetic energy / (N S <d>^2) stays below "
                        "this (and the walls' inertial number below inertial_tol) for "
                        "settle_steps steps"),
            Keyword("inertial_tol", Float(gt=0), default=JAM_INERTIAL_TOL,
                    doc="jammed only while the walls' inertial number (|v_wall| / L) <d> "
                        "sqrt(rho / S) is below this: the paper's quasi-static bound (a "
                        "force-driven wall keeps a creep of order the NLGS tolerance times the "
                        "per-step velocity increment, so a much tighter bound is never met)"),
            Keyword("settle_steps", Int(min=1), default=JAM_SETTLE_STEPS,
                    doc="consecutive steps both criteria must hold (one step below both "
                        "happens in a creeping packing not yet jammed)"),
            Keyword("step", Float(gt=0, le=1), default=None,
                    doc="rigid step as a fraction of the confinement time <d> sqrt(rho/S) "
                        "(default 0.02; benchmarks/rigid_prep.py measures the others); "
                        "a 'timestep' command overrides it"),
            Keyword("anderson", Int(min=0, max=20), default=JAM_ANDERSON,
                    doc="Anderson memory of the preparation's NLGS (the solver line's anderson "
                        "is the soft stage's), its sweep order varied solve by solve; 0: plain "
                        "NLGS, LMGC90's solver. N = 500 jams 3-5x faster than plain (42-55 s "
                        "against 129-272 s), phi_0 and Z_0 within the seed-to-seed spread; at "
                        "N = 100 its Z_0 came out 0.09-0.18 higher in four seeds (the rigid "
                        "frictional forces are not unique): docs/speed_accuracy.md"),
        ])
    example = "prepare jam stress $(1.0e-4*v_E)"
    lammps = "fix deform / fix press/berendsen + minimize"
    lmgc90 = "a rigid pre-compaction scene, then replacing bodies by meshes"
    category = "protocol"

    def run(self, args, ctx):
        ctx.sim.prepare_jam(stress=args.stress, max_steps=args.max_steps, ke_tol=args.ke_tol,
                            step=args.step, anderson=args.anderson,
                            inertial_tol=args.inertial_tol, settle_steps=args.settle_steps)


@command("compress")
class Compress(Command):
    """Compress isotropically: the four walls move inward at a given inertial number or speed.

    ``inertial I0``: wall speed v = I0 L0 / (<d> sqrt(rho / S)) (the paper,
    with S the preparation stress); ``velocity V``: wall speed V in m/s.
    """

    schema = Schema(positional=[
        Param("mode", Choice(("isotropic",)), doc="loading"),
        Param("drive", Choice({
            "inertial": [Param("inertial", Float(gt=0), metavar="I0", doc="inertial number")],
            "velocity": [Param("velocity", Float(gt=0), units="m/s", metavar="V", doc="wall speed")],
        }), doc="how the wall speed is set"),
    ])
    example = "compress isotropic inertial 1.0e-4"
    lammps = "fix deform ... erate / vel"
    lmgc90 = "imposeDrivenDof on the walls"
    category = "protocol"

    def run(self, args, ctx):
        ctx.sim.compress_isotropic(inertial=args.inertial, velocity=args.velocity)


@command("run")
class Run(Command):
    """Advance N steps, or until a condition on thermo quantities holds.

    ``run until COND`` checks COND (an expression of thermo keywords and
    ``v_`` variables, e.g. ``PE >= 0.3``) every step; ``max_steps`` bounds it.
    """

    default_subcommand = "steps"
    subcommands = {
        "steps": Schema(positional=[Param("steps", Int(min=0), metavar="N", doc="number of steps")]),
        "until": Schema(
            positional=[Param("condition", Expr(THERMO_KEYWORDS, "condition"), nargs="rest",
                              metavar="COND", doc="stop when true")],
            keywords=[Keyword("max_steps", Int(min=1), default=10_000_000,
                              doc="stop with an error after this many steps")]),
    }
    example = "run 1000\nrun until PE >= 0.3 max_steps 500000"
    lammps = "run N (and fix halt for conditions)"
    lmgc90 = "the time loop of command.py"
    category = "protocol"

    def run(self, args, ctx):
        if args.subcommand == "steps":
            ctx.sim.run(steps=args.steps)
            return
        expr = args.condition
        variable = ctx.variables.number

        def holds(thermo, expr=expr, variable=variable):
            return expr.truth(thermo.__getitem__, variable)
        ctx.sim.run_until(Condition(expr.text, expr.names, holds), max_steps=args.max_steps)
