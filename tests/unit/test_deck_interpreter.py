"""The interpreter: control flow, variables, include, -var, schema-typed
arguments reaching the Simulation."""

import io

import pytest

from deckrun.errors import DeckError, NumericalFailure
from deckrun.interpreter import Interpreter
from deckrun.simulation import Simulation


def run(text, check=False, variables=None, folder=".", **kw):
    out = io.StringIO()
    interp = Interpreter(check=check, variables=variables, stdout=out, **kw)
    status = interp.run_text(text, "t.deck", folder=folder)
    return out.getvalue().splitlines(), interp, status


def test_print_substitutes_variables_and_immediates():
    lines, _, _ = run('variable n index 3\nprint "n=${n} sq=$(v_n^2)" \nprint \'raw ${n}\'\n')
    assert lines == ["n=3 sq=9", "raw ${n}"]


def test_loop_over_index_variable_with_next_and_jump():
    deck = """variable mu index 0.0 0.2 0.4
label sweep
print "mu ${mu}"
next mu
jump SELF sweep
print done
"""
    lines, interp, _ = run(deck)
    assert lines == ["mu 0.0", "mu 0.2", "mu 0.4", "done"]
    assert "mu" not in interp.variables   # exhausted variables are deleted (LAMMPS)


def test_loop_style_and_pad():
    lines, _, _ = run('variable i loop 2 4\nlabel a\nprint "${i}"\nnext i\njump SELF a\n'
                      'variable j loop 10 pad\nprint "${j}"\n')
    assert lines == ["2", "3", "4", "01"]


def test_command_line_var_wins_over_index_definition():
    lines, _, _ = run('variable N index 500\nprint "${N}"\n', variables={"N": ["12"]})
    assert lines == ["12"]


def test_command_line_list_feeds_next():
    lines, _, _ = run('variable s index a\nlabel l\nprint "${s}"\nnext s\njump SELF l\n',
                      variables={"s": ["x", "y"]})
    assert lines == ["x", "y"]


def test_equal_is_reevaluated_at_each_reference():
    deck = """variable a string 1
variable b equal 2*v_a
print "${b}"
variable a string 5
print "${b}"
"""
    lines, _, _ = run(deck)
    assert lines == ["2", "10"]


def test_string_redefinition_replaces_and_delete():
    lines, interp, _ = run('variable s string one\nvariable s string two\nprint "${s}"\nvariable s delete\n')
    assert lines == ["two"] and "s" not in interp.variables


def test_substitution_making_several_words():
    _, interp, _ = run('variable g string "0 -9.81"\ngravity ${g}\n')
    assert interp.sim.gravity == (0.0, -9.81)


def test_if_then_elif_else():
    deck = """variable i loop 3
label top
if "${i} == 1" then "print one" elif "${i} == 2" "print two" "print deux" else "print many"
next i
jump SELF top
"""
    lines, _, _ = run(deck)
    assert lines == ["one", "two", "deux", "many"]


def test_if_commands_are_substituted_when_they_run():
    lines, _, _ = run('if "1" then "variable b index 3" "print ${b}" "print \'$(v_b+1)\'"\n')
    assert lines == ["3", "$(v_b+1)"]


def test_jump_inside_if_abandons_rest_of_branch():
    deck = """variable i loop 3
label top
next i
if "1" then "jump SELF top" "print never"
print end
"""
    lines, _, _ = run(deck)
    assert lines == ["end"]


def test_quit_stops_and_sets_status():
    lines, _, status = run("print a\nquit 3\nprint b\n")
    assert lines == ["a"] and status == 3


def test_include_through_two_levels_relative_to_including_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "main.deck").write_text('variable x index 1\ninclude sub/one.inc\nprint "back ${y}"\n')
    (tmp_path / "sub" / "one.inc").write_text('include two.inc\nprint "one"\n')
    (tmp_path / "sub" / "two.inc").write_text('variable y index 7\nprint "two ${x}"\n')
    out = io.StringIO()
    Interpreter(stdout=out).run_file(str(tmp_path / "main.deck"))
    assert out.getvalue().splitlines() == ["two 1", "one", "back 7"]


def test_error_in_included_file_names_that_file(tmp_path):
    (tmp_path / "main.deck").write_text("include inc/a.inc\n")
    (tmp_path / "inc").mkdir()
    (tmp_path / "inc" / "a.inc").write_text("units si\nseed -1\n")
    with pytest.raises(DeckError) as info:
        Interpreter(check=True).run_file(str(tmp_path / "main.deck"))
    err = info.value
    assert err.file.endswith("inc/a.inc") and (err.line, err.col) == (2, 6)


def test_jump_to_another_file(tmp_path):
    (tmp_path / "a.deck").write_text("print a\njump b.deck go\nprint never\n")
    (tmp_path / "b.deck").write_text("print skipped\nlabel go\nprint b\n")
    out = io.StringIO()
    Interpreter(stdout=out).run_file(str(tmp_path / "a.deck"))
    assert out.getvalue().splitlines() == ["a", "b"]


def test_print_file_log_and_echo(tmp_path):
    deck = 'echo yes\nprint "x" file p.txt\nprint "y" append p.txt screen no\nlog other.log\nprint z\n'
    lines, interp, _ = run(deck, output_dir=tmp_path, log="first.log")
    interp.close()
    assert (tmp_path / "p.txt").read_text() == "x\ny\n"
    assert "echo yes" in (tmp_path / "first.log").read_text()
    assert "z" in (tmp_path / "other.log").read_text()
    assert lines[:2] == ['print "x" file p.txt', "x"]


def test_check_mode_terminates_infinite_loop_and_runs_no_handler():
    deck = "label a\nparticles create 10 shape disk diameter 1 material m\njump SELF a\n"
    _, interp, status = run("material m rigid E 1\n" + deck, check=True)
    assert status == 0


def test_check_mode_catches_missing_label_in_untaken_branch():
    with pytest.raises(DeckError, match="missing label 'nowhere'"):
        run('if "0" then "print x"\nlabel here\njump SELF nowhere\n', check=True)


def test_settings_commands_fill_simulation():
    deck = """units si
seed 7
material rubber neohookean E 2e6 nu=0.45 density 900
mesh triangles 50 formulation T6 min_angle 25
friction particle-wall 0.1 particle-particle=0.3
solver nlgs tol 1e-5 theta 0.6 norm maxm adaptive yes
thermo 10 step phi PE
timestep 1e-6
gravity 0 -9.81
dump particles every 50 file out/p
compute f force_pdf bins 20
"""
    sim = Simulation()
    Interpreter(sim).run_text(deck)
    assert sim.seed == 7
    assert sim.materials["rubber"].E == 2e6 and sim.materials["rubber"].nu == 0.45
    assert (sim.mesh_settings.triangles, sim.mesh_settings.formulation) == (50, "T6")
    assert (sim.friction.particle_particle, sim.friction.particle_wall) == (0.3, 0.1)
    s = sim.solver_settings
    assert (s.tol, s.theta, s.norm, s.adaptive, s.max_sweeps) == (1e-5, 0.6, "maxm", True, 10000)
    assert sim.thermo_settings.columns == ("step", "phi", "PE")
    assert sim.timestep == 1e-6 and sim.gravity == (0.0, -9.81)
    assert str(sim.dumps[0].path) == "out/p" and sim.computes["f"].options["bins"] == 20


def test_engine_failure_carries_the_deck_position(tmp_path):
    deck = ("material m linear E 1e6\nparticles create 5 shape polygon 5 diameter 1e-3 material m\n"
            "walls box\nprepare jam stress 100 max_steps 2\n")
    with pytest.raises(NumericalFailure, match="prepare jam: not jammed after 2 steps") as info:
        run(deck, output_dir=tmp_path)
    assert info.value.deck_pos.line == 4


def test_typed_arguments_reach_handlers(monkeypatch):
    seen = {}
    monkeypatch.setattr(Simulation, "create_particles", lambda self, **kw: seen.update(kw))
    monkeypatch.setattr(Simulation, "run_until", lambda self, condition, max_steps: seen.update(
        cond=condition, max_steps=max_steps))
    deck = ("variable N index 20\nmaterial m linear E 1e6\n"
            "particles create ${N} shape polygon 5 diameter 1e-3 spread 0.8 1.2 material m\n"
            "run until PE >= 0.3 && phi > 0.5 max_steps 99\n")
    run(deck)
    assert seen["count"] == 20 and seen["shape"] == "polygon" and seen["sides"] == 5
    assert seen["spread"] == (0.8, 1.2) and seen["phi_init"] is None
    assert seen["max_steps"] == 99 and seen["cond"].names == {"PE", "phi"}
    assert seen["cond"].holds({"PE": 0.4, "phi": 0.9}) and not seen["cond"].holds({"PE": 0.2, "phi": 0.9})


def test_relative_output_paths_resolve_against_output_dir(tmp_path):
    sim = Simulation(output_dir=tmp_path)
    Interpreter(sim, output_dir=tmp_path).run_text("dump contacts file c\n")
    assert sim.dumps[0].path == tmp_path / "c"
