"""The typed references of the Python API are the contract's models with positional constructors, and
``import unopush`` exports the client names without importing Zenoh."""

from __future__ import annotations

import subprocess
import sys

import pytest
import unopush
from unopush.client.goals import tracking_goal
from unopush.errors import ProtocolError
from unopush.protocol import CircleRef, Goal, LetterRef, SquareRef, WaypointsRef, decode


@pytest.mark.parametrize("typed, contract", [
    (unopush.Circle(0.1, clockwise=True), CircleRef(radius_m=0.1, clockwise=True)),
    (unopush.Circle(), CircleRef()),
    (unopush.Square(0.25), SquareRef(side_m=0.25)),
    (unopush.Letter("R", height_m=0.1), LetterRef(letter="R", height_m=0.1)),
    (unopush.Waypoints([[0, 0], [0.03, 0]]), WaypointsRef(points=[[0.0, 0.0], [0.03, 0.0]])),
])
def test_a_typed_reference_is_the_contract_message(typed, contract):
    assert isinstance(typed, type(contract))
    assert typed.to_dict() == contract.to_dict()
    goal = tracking_goal(typed, model="m")
    assert decode(Goal, goal.to_bytes()).reference == contract


def test_out_of_range_values_are_refused_as_the_contract_refuses_them():
    with pytest.raises(ValueError):
        unopush.Circle(-0.1)
    with pytest.raises(ValueError):
        unopush.Letter("Z")


def test_waypoints_take_arrays_and_csv_files_keeping_theta(tmp_path):
    import numpy as np

    assert unopush.Waypoints(np.array([[0.0, 0.0, 0.5], [0.02, 0.0, 0.5]])).points[1] == [0.02, 0.0, 0.5]
    csv = tmp_path / "line.csv"
    csv.write_text("x,y,theta\n0,0,0\n0.03,0,0.3\n")
    assert unopush.Waypoints.from_csv(csv).points == [[0.0, 0.0, 0.0], [0.03, 0.0, 0.3]]


def test_a_bad_reference_dict_is_a_protocol_error_naming_the_field():
    with pytest.raises(ProtocolError) as err:
        tracking_goal({"kind": "circle", "radius_m": 5.0}, model="m")
    assert err.value.field.startswith("reference")


def test_import_unopush_is_cheap_and_the_names_load_on_use():
    code = ("import sys, unopush; assert 'zenoh' not in sys.modules and 'pydantic' not in sys.modules; "
            "assert unopush.Client is unopush.UnoPushClient; import unopush.client.async_api as a; "
            "assert unopush.AsyncClient is a.AsyncClient; print(sorted(set(unopush.__all__) - set(dir(unopush))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    with pytest.raises(AttributeError):
        unopush.NoSuchName  # noqa: B018
