"""`unopush study sim --controller analytic`: the whole spec of each object goes into its goals."""

import json

from unopush.bench.study_sim import _spec_data
from unopush.protocol import AnalyticModelSource
from unopush_sim.spec import builtin_spec_data, parse_spec


def test_analytic_goals_carry_the_objects_whole_spec(tmp_path):
    assert _spec_data("D") == builtin_spec_data("D")
    spec = {**builtin_spec_data("X"), "name": "Xfile"}
    path = tmp_path / "x.json"
    path.write_text(json.dumps(spec))
    data = _spec_data(str(path))
    assert parse_spec(AnalyticModelSource(source="analytic", spec=data).spec).name == "Xfile"


def _row(obj, seed, status="succeeded", mae=1.0, max_mm=5.0, steps=1000):
    done = status == "succeeded"
    return {"object": obj, "setting": 2, "seed": seed, "status": status, "mae_mm": mae if done else None,
            "max_error_mm": max_mm if done else None, "steps": steps}


def test_the_summary_counts_an_aborted_run_and_keeps_it_out_of_the_means():
    from unopush.bench.study_sim import summarise

    runs = [_row("A", 0, mae=0.5, max_mm=2.0, steps=1700), _row("A", 1, mae=1.5, max_mm=4.0, steps=1900),
            _row("B", 0, mae=4.0, max_mm=15.0, steps=3000), _row("B", 1, status="aborted", steps=4000)]
    s = summarise(runs, [2])
    assert s["#2"] == {"runs": 4, "completed": "3/4", "mean_mae_mm": 2.0, "worst_max_error_mm": 15.0,
                       "mean_steps": 2650}
    assert s["A #2"]["completed"] == "2/2" and s["A #2"]["mean_mae_mm"] == 1.0
    assert s["B #2"] == {"runs": 2, "completed": "1/2", "mean_mae_mm": 4.0, "worst_max_error_mm": 15.0,
                         "mean_steps": 3500}


def test_seeds_are_a_list_and_seed_is_its_alias():
    from unopush.bench.study_sim import _parser

    assert _parser().parse_args(["--seeds", "0,1,2"]).seeds == [0, 1, 2]
    assert _parser().parse_args(["--seed", "3"]).seeds == [3]
    assert _parser().parse_args([]).seeds == [0]


def test_sim_args_reach_the_sims_command_line():
    import shlex

    from unopush.bench.study_sim import _parser

    args = _parser().parse_args(["--sim-args", "--speed-limit-mps 0.25"])
    assert shlex.split(args.sim_args) == ["--speed-limit-mps", "0.25"]
    assert _parser().parse_args([]).sim_args == ""
