"""The compaction protocol and running: prepare, compress, run."""

from __future__ import annotations

from dataclasses import fields

from deckrun.driver.protocol import JAM_ANDERSON
from deckrun.driver.shear import RESIDUAL_PHI_TOL, RESIDUAL_QP_TOL, RESIDUAL_WINDOW
from deckrun.errors import DeckError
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


@command("shear")
class Shear(Command):
    """Shear biaxially: the axial walls approach at a set strain rate, the lateral stress is held.

    The bottom and top walls move towards each other at v each: ``inertial
    I0`` sets the axial strain rate's inertial number, v = I0 H0 / (2 <d>
    sqrt(rho / sigma_3)) (H0 the box height when the shear starts; the rate
    2 v / H0 times <d> sqrt(rho / sigma_3) is I0); ``velocity V`` gives v in
    m/s. The left wall is fixed and the right wall is driven by the force
    sigma_3 H (N/m), H the current box height, updated every step; its mass
    is one column of particles, rho H0 <d>. The axial walls are lengthened
    to overhang the box by its larger side at each end, so the corners stay
    closed as it widens. The strains of the ``eps_a`` and ``eps_v`` thermo
    keywords start here. The integrator is the solver's: ``auto`` runs the
    quasi-static one while I0 <= auto_inertial, as for ``compress``.

    After every run the residual-state test is reported (a line after the
    thermo table, ``shear`` in run.json): over the last ``residual_window``
    of axial strain, the least-squares trends of q/p and of phi across the
    window are within ``qp_tol`` and ``phi_tol``; the means and standard
    deviations over the window are the residual values.

    ``simple`` shears a periodic cell (``walls periodic``) at constant
    normal stress: its lattice vector a2 tilts at the shear rate gamma_dot
    = I0 / (<d> sqrt(rho / p)) (``inertial I0``), or its top edge moves at
    V m/s relative to the bottom one (``velocity V``, gamma_dot = V / H),
    a1 fixed, while the cell's height H follows the normal stress p
    (``pressure``, default the cell's P when the shear starts) with the
    inertia of one row of particles. The cell is remapped when a2 tilts
    past half the width (Lees-Edwards). ``gamma_s`` (the shear strain since
    here) and ``tau_p`` (shear over normal stress of the contacts) are its
    thermo keywords. Its residual-state test is the biaxial one's with
    gamma_s for eps_a and tau/p for q/p (``residual_window`` in shear
    strain, ``qp_tol`` of tau/p), on the values of every thermo row.
    """

    schema = Schema(
        positional=[
            Param("mode", Choice(("biaxial", "simple")), doc="loading"),
            Param("drive", Choice({
                "inertial": [Param("inertial", Float(gt=0, le=1), metavar="I0",
                                   doc="inertial number of the axial strain rate (simple: of "
                                       "the shear rate)")],
                "velocity": [Param("velocity", Float(gt=0), units="m/s", metavar="V",
                                   doc="speed of each axial wall (simple: of the cell's top "
                                       "edge relative to its bottom)")],
            }), doc="how the axial wall speed (the shear rate) is set"),
        ],
        keywords=[
            Keyword("lateral_stress", Float(gt=0), default=None, units="Pa",
                    doc="sigma_3 held on the lateral walls (default: the wall pressure P when "
                        "the shear starts, the confinement the packing carries)"),
            Keyword("pressure", Float(gt=0), default=None, units="Pa",
                    doc="simple: the normal stress held on the periodic cell (default: the "
                        "cell's P when the shear starts)"),
            Keyword("residual_window", Float(gt=0, le=1), default=RESIDUAL_WINDOW,
                    doc="axial strain window of the residual-state test (the last part of "
                        "the shear)"),
            Keyword("qp_tol", Float(gt=0), default=RESIDUAL_QP_TOL,
                    doc="largest change of q/p along its trend across the window at a "
                        "residual state (an order of magnitude below the 0.21 between N = 500 "
                        "pentagons and disks, docs/shear.md)"),
            Keyword("phi_tol", Float(gt=0), default=RESIDUAL_PHI_TOL,
                    doc="largest change of phi along its trend across the window at a "
                        "residual state (an order of magnitude below the 0.033 between N = 500 "
                        "pentagons and disks)"),
        ])
    example = "shear biaxial inertial 1.0e-4 lateral_stress 1.0e2"
    lammps = "fix deform (one axis) + fix press/berendsen (the other)"
    lmgc90 = "imposeDrivenDof on two walls, a force on the others"
    category = "protocol"

    def run(self, args, ctx):
        if args.mode == "simple":
            if args.lateral_stress is not None:
                raise DeckError("shear simple: lateral_stress is the biaxial shear's; "
                                "give the normal stress as 'pressure'")
            ctx.sim.shear_simple(inertial=args.inertial, velocity=args.velocity,
                                 pressure=args.pressure, window=args.residual_window,
                                 qp_tol=args.qp_tol, phi_tol=args.phi_tol)
            return
        if args.pressure is not None:
            raise DeckError("shear biaxial: pressure is the simple shear's; give the "
                            "lateral stress as 'lateral_stress'")
        ctx.sim.shear_biaxial(inertial=args.inertial, velocity=args.velocity,
                              lateral_stress=args.lateral_stress, window=args.residual_window,
                              qp_tol=args.qp_tol, phi_tol=args.phi_tol)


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
