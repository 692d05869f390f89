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
