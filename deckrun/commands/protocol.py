"""The compaction protocol and running: prepare, compress, run."""

from __future__ import annotations

from dataclasses import fields

from deckrun.driver.protocol import JAM_ANDERSON
from deckrun.settings import JamCriterion
from deckrun.simulation import THERMO_KEYWORDS, Condition
from .registry import Command, command
from .schema import Choice, Expr, Float, Int, Keyword, Param, Schema
from .settings import _keyword

#: the jamming criterion's keywords, generated from its declaration (defaults,
#: bounds, docs: deckrun.settings.JamCriterion)
_JAM_CRITERION_KEYWORDS = [_keyword(f) for f in fields(JamCriterion)]


@command("prepare")
class Prepare(Command):
    """Jam the packing: rigid isotropic compaction under wall stress S.

    The particles are rigid while the four walls push with stress S until the
    packing is jammed: kinetic energy and wall motion below thresholds for
    settle_steps steps in a row (quiet), or the mean packing fraction
    standing still over a window of steps (stationary: walls that oscillate
    about a fixed box, as frictionless near-disks' do); L0 and phi_0 are
    recorded, then the particles become soft. A soft disk is jammed as the
    rigid polygon of its mesh boundary, the shape it softens into, so that
    the jammed contacts stay closed when it does. Neither test met within
    max_steps steps stops the run (NotJammed, exit status 3) with the values
    each test reached, the last state written as ``last_good_*.vtu`` and
    ``last_good.restart``.
    """

    schema = Schema(
        positional=[Param("method", Choice(("jam",)), doc="preparation method")],
        keywords=[
            Keyword("stress", Float(gt=0), required=True, units="Pa", doc="confining wall stress sigma_0"),
            *_JAM_CRITERION_KEYWORDS,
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
                            inertial_tol=args.inertial_tol, settle_steps=args.settle_steps,
                            window=args.window, phi_tol=args.phi_tol)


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
