"""Settings commands: units, seed, material, mesh, friction, solver,
timestep, gravity.  They store plain values on the Simulation (the
dataclasses of ``deckrun.settings``, whose defaults the keywords take)."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from deckrun.fem.elements import FORMULATIONS
from deckrun.fem.material import MODELS
from deckrun.settings import FIDELITY_PRESETS, MeshSettings, SolverSettings
from deckrun.solver import integrator, integrator_styles as integrators

from .registry import Command, command
from .schema import Bool, Choice, ConversionError, Float, Int, Keyword, Param, PathArg, Schema, Str

_SOLVER_FIELDS = {f.name: f for f in fields(SolverSettings)}


def _keyword(f) -> Keyword:
    """The deck keyword of a settings field (type, bounds, default, doc from the field)."""
    meta = dict(f.metadata)
    doc = meta.pop("doc", "")
    meta.pop("engine", None)
    if f.name == "integrator" and f.type in (str, "str"):
        value = Choice(tuple(integrators.integrator_keywords()))
    elif "choices" in meta:
        value = Choice(meta.pop("choices"))
    elif f.type in (bool, "bool"):
        value = Bool()
    elif f.type in (int, "int"):
        value = Int(**meta)
    else:
        value = Float(**meta)
    return Keyword(f.name, value, default=f.default, doc=doc)

_MESH_DEFAULTS = MeshSettings()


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
            Param("model", Choice(MODELS), doc="constitutive model"),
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
        ctx.defined.setdefault("material_model", {})[args.name] = args.model

    def run(self, args, ctx):
        ctx.sim.add_material(name=args.name, model=args.model, E=args.E, nu=args.nu,
                             density=args.density)


#: the most triangles (and graded boundary nodes) of a particle's mesh: gmsh
#: makes 1e5 in about a second, and a count the mesher would spend hours on
#: (a typo, 2147483648) is refused at the deck line
MAX_TRIANGLES = 100_000


@command("mesh")
class Mesh(Command):
    """Set the reference mesh of soft particles, or read a grain shape from a mesh file.

    Without a sub-command word: the triangle count, element formulation
    and minimum angle of the meshes made for disks and polygons.  One reference mesh
    per shape is made with gmsh and shared (scaled and rotated) by every
    particle of that shape.  ``T3-ANP`` (default) averages the volumetric
    term at the nodes and does not lock at nu near 0.5; ``T3-ES`` is T3-ANP
    with its shear part on edge-based smoothing cells (ES-FEM: one strain
    per mesh edge, the mean over the two triangles beside it): half the
    linear triangle's excess bending stiffness (docs/validation.md) at the
    same mesh, its P/E error on packings in docs/speed_accuracy.md; ``T3`` is the plain
    linear triangle the paper used; ``T6`` is quadratic with mean dilatation
    (P2/P0: one pressure per element, which cannot carry a pressure
    gradient at nu near 0.5); ``T6-ANP`` is the quadratic triangle with a
    continuous piecewise-linear dilatation (the pressure space of
    Taylor-Hood P2/P1), locking-free and exact for a linear pressure
    gradient.
    ``boundary M`` grades the mesh toward the boundary, where the contacts
    are: exactly M boundary nodes (a multiple of a polygon's sides) and an
    interior that coarsens away from them, the element count still
    ``triangles``; the uniform mesh of 92 triangles has 25 boundary nodes on
    a pentagon and 22 on a disk.

    ``mesh read FILE [name NAME]`` reads a grain from any 2D triangle mesh
    meshio reads (gmsh ``.msh``, ``.vtu``, ``.vtk``, ...), concave or
    irregular, and defines it as the shape ``NAME`` (default: the file name
    without its extension) for ``particles create ... shape mesh NAME`` and
    ``particle add shape mesh NAME``.  The file's triangles are the
    particle's T3 mesh as they are (``triangles`` and ``min_angle`` do not
    apply); ``formulation T6`` (or ``T6-ANP``) adds a mid-side node on every edge, and
    ``T3-ANP`` and ``T3-ES`` use the T3 mesh.  Diameter: a particle's ``diameter`` is
    twice its circumradius about its area centroid (the farthest node from
    the centroid is at d/2: for a regular polygon its circumdiameter); the
    particle's position is its area centroid, so the file's units and
    origin do not matter.  Validation, each an error naming the node or
    element (numbered from 0 in the file's order): a third coordinate must
    be 0; ``vertex`` and ``line`` cells are ignored, other cells than
    triangles refused; every node used by a triangle; no element given
    twice; no coincident nodes (within 1e-9 of the mesh size); no
    degenerate elements; all elements
    counter-clockwise, or all clockwise (then reversed, with a note), never
    mixed (an inverted mesh); at most two elements per edge, on opposite
    sides; the boundary one closed loop (holes and separate parts are
    refused).  ``--check`` reads and validates the file too, so that these
    errors come at check time.
    """

    default_subcommand = "settings"
    subcommands = {
        "settings": Schema(keywords=[
            Keyword("triangles", Int(min=1, max=MAX_TRIANGLES), default=_MESH_DEFAULTS.triangles,
                    doc="target number of triangles per particle (±10%)"),
            Keyword("formulation", Choice(FORMULATIONS), default=_MESH_DEFAULTS.formulation,
                    doc="element formulation: T3, T3-ANP (nodal-averaged volume), T3-ES "
                        "(T3-ANP with edge-smoothed shear), T6 (P2/P0) or T6-ANP (P2 with a "
                        "P1 dilatation)"),
            Keyword("min_angle", Float(gt=0, lt=60), default=_MESH_DEFAULTS.min_angle,
                    units="deg", doc="smallest angle allowed"),
            Keyword("boundary", Int(min=3, max=MAX_TRIANGLES), default=_MESH_DEFAULTS.boundary,
                    doc="boundary nodes per particle of a mesh graded toward the boundary "
                        "(a multiple of a polygon's sides; default: a uniform mesh)"),
        ], renamed={"element": "formulation"}),
        "read": Schema(
            positional=[Param("file", PathArg("input"), doc="2D triangle mesh of one grain")],
            keywords=[Keyword("name", Str(identifier=True), default=None,
                              doc="shape name (default: the file name without extension)")]),
    }
    subcommand_docs = {"settings": "meshes made for disks and polygons",
                       "read": "a grain shape from a mesh file"}
    example = ("mesh triangles 92 formulation T3-ANP\nmesh triangles 92 boundary 40\n"
               "mesh read grains/L.msh name L")
    lammps = "none (LAMMPS has no FEM particles)"
    lmgc90 = "buildMesh2D / lecture of a gmsh mesh, model T3xxx"

    def check(self, args, ctx):
        if args.subcommand != "read":
            return
        name = args.name or Path(args.file).stem
        try:
            Str(identifier=True).convert(name)
        except ConversionError:
            raise args.error("file", f"the file name '{name}' is not a shape name; give one "
                             f"with 'name NAME'") from None
        ctx.defined.setdefault("mesh", set()).add(name)
        if getattr(ctx, "check_mode", False):
            # --check reads and validates the file, so that a broken mesh is
            # an error at check time, at this line
            _read_shape(args, ctx)

    def run(self, args, ctx):
        if args.subcommand != "read":
            # only the keywords this line gives: the rest take the fidelity
            # preset's value or the default
            ctx.sim.set_mesh(**{k: getattr(args, k) for k in
                                ("triangles", "formulation", "min_angle", "boundary")
                                if k in args.given})
            if args.boundary is not None:
                _check_graded_boundary(args, ctx, ctx.sim.mesh_settings.triangles)
            return
        shape = _read_shape(args, ctx)
        ctx.sim.add_user_shape(shape)
        if shape.reoriented:
            print(f"mesh read: every element of '{args.file}' was clockwise; their node "
                  f"order was reversed", file=ctx.stdout)


def _read_shape(args, ctx):
    """The UserShape of ``mesh read FILE``: read and validated, any problem a
    DeckError at the FILE argument."""
    from deckrun.mesh.reference import MeshError
    from deckrun.mesh.user_shape import read_user_shape

    path = ctx.resolve_input(args.file, args, "file")
    try:
        return read_user_shape(path, args.name or Path(args.file).stem, label=args.file)
    except MeshError as exc:
        raise args.error("file", str(exc)) from None


def _check_graded_boundary(args, ctx, triangles):
    """``mesh ... boundary M`` against the particles made so far: an error at
    this line (not at the line that meshes them) when M cannot divide a
    polygon's sides equally or exceeds what ``triangles`` (the line's, else
    the fidelity preset's or the default) can span."""
    from deckrun.mesh.gmsh_mesher import boundary_divisions, check_graded_counts
    from deckrun.mesh.reference import MeshError

    scene = getattr(ctx.sim, "scene", None)
    shapes = {(p.shape, p.n_sides) for p in getattr(scene, "particles", ()) if p.shape != "mesh"}
    try:
        check_graded_counts(triangles, args.boundary)
        for shape, n_sides in sorted(shapes):
            boundary_divisions(shape, n_sides, args.boundary)
    except MeshError as exc:
        raise args.error("boundary", str(exc)) from None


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


class _SolverSchema:
    """The ``solver`` schema, built from :class:`SolverSettings` and every
    registered integrator style's settings (each field one keyword), and
    built again when a style registers after it was first read."""

    def __init__(self):
        self._built = (None, None)

    def __get__(self, obj, owner=None) -> Schema:
        version, schema = self._built
        integrators.integrator_names()          # the built-in styles registered
        if version != integrator.REGISTRY_VERSION[0]:
            keywords = [_keyword(f) for f in fields(SolverSettings) if f.name != "name"]
            keywords += [_keyword(f) for _, f in integrators.settings_fields()]
            schema = Schema(positional=[Param("name", Choice(_SOLVER_FIELDS["name"].metadata["choices"]),
                                              doc="solver")], keywords=keywords)
            self._built = (integrator.REGISTRY_VERSION[0], schema)
        return schema


@command("solver")
class Solver(Command):
    """Set the contact solver (NLGS) and the time integrator.

    Nonlinear Gauss-Seidel on exact Signorini + Coulomb, convergence
    measured by LMGC90's norms. ``integrator dynamic`` is the Moreau-Jean
    theta scheme at the ``timestep`` (default: one element's shear-wave
    transit); ``integrator quasistatic`` is backward Euler whose step moves
    the walls by ``strain_step`` of the box side, hundreds of transit times;
    ``auto`` (default) runs quasi-statically while ``compress`` loads at an
    inertial number I0 <= ``auto_inertial`` (1e-3), dynamically otherwise
    (the rigid preparation, impacts, free flight, fast loading).

    Each integrator style declares its own keywords (those whose doc starts
    with ``dynamic integrator`` or ``quasistatic``): its step control and
    the policies tuned on the paper's compactions, each with the
    measurement behind its default. A ``solver`` line sets every keyword it
    names and resets the others to their defaults (or the ``fidelity``
    preset's); a style's keywords apply whenever that style runs.
    """

    schema = _SolverSchema()
    example = "solver nlgs tol 1e-4 theta 0.5 integrator auto strain_step 1e-4"
    lammps = "run_style / min_style (solver choice)"
    lmgc90 = "nlgs_ExSolver('Stored_Delassus_Loops', 'Quad', tol, relax, ...), TimeEvolution theta"

    def run(self, args, ctx):
        # the keywords this line gives; the others take the fidelity preset's
        # value or their default (a solver line resets what it does not name)
        names = [f.name for f in fields(SolverSettings)] + \
            [f.name for _, f in integrators.settings_fields()]
        ctx.sim.set_solver(**{n: getattr(args, n) for n in names
                              if n in args.given or n == "name"})


def _fidelity_doc() -> str:
    """The presets' paragraph of the fidelity docstring (indented like it)."""
    return "\n\n    ".join(f"``{p.name}``: {p.doc}." for p in FIDELITY_PRESETS.values())


@command("fidelity")
class Fidelity(Command):
    """Choose speed or accuracy with one word: a preset of the fidelity knobs.

    A preset sets the knobs a deck does not set itself: the element
    formulation and triangles per particle (``mesh``), the NLGS tolerance
    and the quasi-static strain step (``solver``). A keyword the deck's
    ``mesh`` or ``solver`` line gives wins over the preset, wherever the
    ``fidelity`` line stands, so ``fidelity fast`` with ``mesh triangles
    92`` is the fast preset at 92 triangles. Each preset's cost and error
    were measured on the paper's quasi-static compaction, 100 and 16
    pentagons and 16 disks, mu = 0 and 0.4 (docs/speed_accuracy.md, "The
    speed/accuracy front", and docs/img/front_n100.png). Like ``mesh``, it must come before
    the particles are meshed (a particle meshed already keeps its mesh).

    {presets}
    """

    schema = Schema(positional=[Param("preset", Choice(tuple(FIDELITY_PRESETS)),
                                      doc="preset: " + " | ".join(FIDELITY_PRESETS))])
    example = "fidelity fast"
    lammps = "none (the nearest: a package's accuracy keyword, e.g. kspace_style ... accuracy)"
    lmgc90 = "none (each knob is set in the generation and computation scripts)"

    def run(self, args, ctx):
        ctx.sim.set_fidelity(args.preset)


Fidelity.__doc__ = Fidelity.__doc__.replace("{presets}", _fidelity_doc())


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
