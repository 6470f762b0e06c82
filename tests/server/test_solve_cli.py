"""``lazytamp solve``: exit codes 0 / 1 / 2, plan and statistics output, --json."""

from __future__ import annotations

import json
from pathlib import Path

from lazytamp.server.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def test_solves_the_example_and_writes_json(tmp_path, capsys):
    out = tmp_path / "out.json"
    args = ["solve", str(EXAMPLES / "pickplace2d.json"), "--seed", "1", "--json", str(out)]
    rc = main([*args, "--values"])
    text = capsys.readouterr().out
    assert rc == 0
    lines = text.strip().splitlines()
    assert lines[0].startswith("(pick ") and "?g=" in lines[0]
    assert lines[-1].startswith("status=solved skeletons=")
    data = json.loads(out.read_text())
    assert data["stats"]["status"] == "solved" and data["stats"]["seed"] == 1
    assert data["violations"] == []
    assert len(data["plan"]) == len(lines) - 1
    # without --values only the actions are printed
    assert main(args) == 0
    plain = capsys.readouterr().out.strip().splitlines()
    assert [ln.split("  ")[0] for ln in lines[:-1]] == plain[:-1]


def test_not_solved_exits_1_and_says_why(capsys):
    rc = main(["solve", str(EXAMPLES / "bottleneck.json"), "--no-feedback", "--time-limit", "0.3"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "not solved (deadline): time limit of 0.3 s" in out


def test_bottleneck_example_with_feedback(capsys):
    rc = main(["solve", str(EXAMPLES / "bottleneck.json"), "--n-max", "5", "--time-limit", "5"])
    assert rc == 0 and "(open-lid far)" in capsys.readouterr().out


def test_bad_input_exits_2_naming_file_or_field(tmp_path, capsys):
    bad = json.loads((EXAMPLES / "pickplace2d.json").read_text())
    bad["scene"]["blocks"][0]["height"] = "tall"
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(bad))
    assert main(["solve", str(p)]) == 2
    err = capsys.readouterr().err
    assert f"{p}: scene.blocks.0.height" in err and "Traceback" not in err
    p.write_text('{"domain": "pickplace2d",\n  oops}')
    assert main(["solve", str(p)]) == 2
    assert f"{p}:2:3: invalid JSON" in capsys.readouterr().err
    assert main(["solve", str(tmp_path / "missing.json")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["solve", str(EXAMPLES / "bottleneck.json"), "--beam-width", "0"]) == 2
    assert "--beam-width" in capsys.readouterr().err


def test_heuristic_costs_flag_reaches_the_planner(tmp_path, capsys, monkeypatch):
    import lazytamp.domains.solve as solve_mod

    seen = []
    real = solve_mod.solve_document

    def spy(data, config, **kw):
        seen.append(config.heuristic_costs)
        return real(data, config, **kw)

    monkeypatch.setattr(solve_mod, "solve_document", spy)
    ex = str(EXAMPLES / "pickplace2d.json")
    for flag in ([], ["--heuristic-costs", "unit"], ["--heuristic-costs", "feedback"]):
        assert main(["solve", ex, *flag]) == 0
    assert seen == ["feedback", "unit", "feedback"]  # the default is LazyConfig's
    try:
        rc = main(["solve", ex, "--heuristic-costs", "both"])
    except SystemExit as exc:  # argparse refuses the choice
        rc = exc.code
    assert rc == 2 and "--heuristic-costs" in capsys.readouterr().err


def test_every_lazy_config_field_is_a_flag_with_its_default():
    import argparse
    import dataclasses

    from lazytamp.planner.structs import LazyConfig
    from lazytamp.server.cli_options import model_from_arguments
    from lazytamp.server.commands import solve
    from lazytamp.server.models import LAZY_FIELDS, SolverConfig

    parser = argparse.ArgumentParser()
    solve.add_arguments(parser)
    args = parser.parse_args(["p.json"])
    # a flag not given stays out of the namespace; the model gives LazyConfig's default
    assert not any(f.name in args for f in dataclasses.fields(LazyConfig))
    assert model_from_arguments(SolverConfig, args, LAZY_FIELDS).lazy_config() == LazyConfig()
    flags = {a.dest: a.option_strings for a in parser._actions}
    for f in dataclasses.fields(LazyConfig):
        action = parser._option_string_actions[flags[f.name][0]]
        assert f"default: {f.default}" in action.help or "default on" in action.help, f.name
    assert flags["feedback"] == ["--no-feedback"] and flags["n_max"] == ["--n-max"]
    assert parser.parse_args(["p.json", "--no-feedback"]).feedback is False
    assert parser._option_string_actions["--priority"].choices == ["astar", "levints"]


def _spy_configs(monkeypatch):
    import lazytamp.domains.solve as solve_mod

    seen = []
    real = solve_mod.solve_document

    def spy(data, config, **kw):
        seen.append(config)
        return real(data, config, **kw)

    monkeypatch.setattr(solve_mod, "solve_document", spy)
    return seen


def test_named_configuration_with_overrides(tmp_path, capsys, monkeypatch):
    from lazytamp.planner.configs import named_config
    from lazytamp.planner.structs import LazyConfig

    seen = _spy_configs(monkeypatch)
    ex = str(EXAMPLES / "pickplace2d.json")
    out = tmp_path / "out.json"
    assert main(["solve", ex, "--config", "search-only", "--json", str(out)]) == 0
    assert (
        main(["solve", ex, "--config", "search-only", "--n-max", "4", "--max-skeletons", "99"]) == 0
    )
    assert main(["solve", ex, "--config", "lazy-hadd-unit"]) == 0
    # a flag equal to LazyConfig's default still overrides the named configuration
    assert main(["solve", ex, "--config", "search-only", "--priority", "astar"]) == 0
    assert main(["solve", ex]) == 0
    so = named_config("search-only")
    assert seen == [
        so,
        LazyConfig(**{**so.__dict__, "n_max": 4, "max_skeletons": 99}),
        LazyConfig(heuristic_costs="unit"),
        LazyConfig(**{**so.__dict__, "priority": "astar"}),
        LazyConfig(),
    ]
    stats = json.loads(out.read_text())["stats"]
    assert stats["config_name"] == "search-only"
    assert stats["config"]["policy"] == "uniform" and stats["config"]["priority"] == "levints"
    capsys.readouterr()
    try:
        rc = main(["solve", ex, "--config", "beam2"])
    except SystemExit as exc:  # argparse refuses the choice, listing the names
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and "--config" in err and "beam1" in err and "search-only" in err


def test_named_configuration_with_the_learned_policy(capsys, monkeypatch):
    """``beam1`` names the policy "gat"; a hand-built stand-in is registered under that name
    (the learned policy's own tests are its module's)."""
    from tests.planner.registered_policy import FixedPolicy, register_policies

    made = []

    def factory(problem, model):
        made.append(model)
        return FixedPolicy({})

    register_policies(monkeypatch, gat=factory)
    seen = _spy_configs(monkeypatch)
    ex = str(EXAMPLES / "pickplace2d.json")
    assert main(["solve", ex, "--config", "beam1"]) == 0
    # (Beam_10 over this two-block scene is breadth-first: the run only has to start)
    assert main(["solve", ex, "--config", "beam10", "--model", "o.pt", "--time-limit", "0.3"]) in (
        0,
        1,
    )
    assert [(c.search, c.beam_width, c.policy, c.model) for c in seen] == [
        ("beam", 1, "gat", "default"),
        ("beam", 10, "gat", "o.pt"),
    ]
    assert made == ["default", "o.pt"]
    capsys.readouterr()
    assert main(["solve", ex, "--config", "policy-only", "--priority", "astar"]) == 2
    assert "--priority: " in capsys.readouterr().err


def test_a_raising_sampler_is_named_in_the_output(capsys, monkeypatch):
    from lazytamp.domains.registry import get_domain
    from lazytamp.planner.samplers import from_fn

    plugin = get_domain("pickplace2d")
    real = type(plugin).build

    def broken(self, checked, seed=0):
        problem = real(self, checked, seed)
        for name in problem.stream_map:

            def boom(*_args, _name=name):
                raise RuntimeError(f"no solver for {_name}")

            problem.stream_map[name] = from_fn(boom)
        return problem

    monkeypatch.setattr(type(plugin), "build", broken)
    rc = main(["solve", str(EXAMPLES / "pickplace2d.json"), "--time-limit", "20"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "not solved (sampler_error): sampler error: the sampler of stream '" in out
    assert "raised RuntimeError: no solver for " in out
