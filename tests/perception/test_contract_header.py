"""perception_cpp's contract header (include/unoperception/contract.hpp) against service/unopush/protocol.py.

The header is compiled here, through perception_cpp/tools/print_contract.cpp which prints its constants
as JSON, so the test sees the header as it is now (not a stale build). The dump is compared with the
``Keys`` class and with ``Model.model_json_schema()`` of every message the sidecar reads or writes: a
field renamed, added or dropped on either side fails here. Skipped only without a C++ compiler or
without nlohmann-json3-dev (make apt)."""

from __future__ import annotations

import inspect
import json
import re
import shutil
import subprocess

import pytest
from unopush import protocol

from tests.support.processes import REPO

CPP = REPO / "perception_cpp"
DUMP_SOURCE = CPP / "tools" / "print_contract.cpp"
# the sources that publish and subscribe: they must take keys and written field names from the header
TRANSPORT_SOURCES = (CPP / "src" / "main.cpp", CPP / "src" / "zenoh_transport.cpp")
MODELS = ("ImageHeader", "CameraInfo", "ObjectPose", "PoseQuality", "ComponentStatus")
PREFIX = "uno/test"


@pytest.fixture(scope="module")
def contract(tmp_path_factory) -> dict:
    compiler = shutil.which("c++") or shutil.which("g++")
    if compiler is None:
        pytest.skip("no C++ compiler")
    exe = tmp_path_factory.mktemp("contract") / "print_contract"
    build = subprocess.run([compiler, "-std=c++17", "-O0", "-Wall", "-Wextra", "-Werror", f"-I{CPP / 'include'}",
                            str(DUMP_SOURCE), "-o", str(exe)], capture_output=True, text=True, timeout=300)
    if build.returncode != 0 and "nlohmann/json.hpp" in build.stderr:
        pytest.skip("nlohmann-json3-dev is not installed (make apt)")
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30, check=True)
    return json.loads(run.stdout)


def schema_of(model: str) -> dict:
    return getattr(protocol, model).model_json_schema()


def assert_same(what: str, header: list[str], python) -> None:
    only_header, only_python = set(header) - set(python), set(python) - set(header)
    assert not only_header and not only_python, \
        f"{what}: only in contract.hpp {sorted(only_header)}, only in protocol.py {sorted(only_python)}"
    assert len(header) == len(set(header)), f"{what}: repeated in contract.hpp"


def test_schema_version(contract):
    assert contract["schema_version"] == protocol.SCHEMA_VERSION
    for model in MODELS:
        props = schema_of(model)["properties"]
        if "schema" in contract["messages"][model]["fields"]:
            assert props["schema"]["default"] == protocol.SCHEMA_VERSION, model


def test_keys_match_protocol(contract):
    """Each pattern is what its Keys member builds, the member's parameters filled with "{name}"."""
    keys = protocol.Keys(PREFIX + "/")
    assert contract["keys"], contract
    for method, pattern in contract["keys"].items():
        member = getattr(keys, method)
        if callable(member):
            member = member(*(f"{{{name}}}" for name in inspect.signature(member).parameters))
        assert member == f"{PREFIX}/{pattern}", method
    assert keys.status(contract["component"]) == f"{PREFIX}/status/perception"


def test_every_message_is_mirrored(contract):
    assert set(contract["messages"]) == set(MODELS)


@pytest.mark.parametrize("model", MODELS)
def test_fields_match_protocol(contract, model):
    mine = contract["messages"][model]
    schema = schema_of(model)
    props = schema["properties"]
    assert_same(f"{model} fields", mine["fields"], props)
    assert_same(f"{model} required fields", mine["required"], schema.get("required", []))
    for field, values in mine.get("values", {}).items():
        allowed = set(props[field]["enum"])
        if mine["direction"] == "read":
            assert set(values) == allowed, f"{model}.{field}: the sidecar must accept every value protocol.py allows"
        else:
            assert set(values) <= allowed, f"{model}.{field}: the sidecar writes a value protocol.py refuses"
    for field, maximum in mine.get("maximum", {}).items():
        assert props[field]["maximum"] == maximum, f"{model}.{field}"
    for field, items in mine.get("items", {}).items():
        assert props[field]["minItems"] == props[field]["maxItems"] == items, f"{model}.{field}"
    for field, nested in mine.get("nested", {}).items():
        ref = props[field].get("$ref") or props[field]["allOf"][0]["$ref"]
        assert ref.rsplit("/", 1)[-1] == nested, f"{model}.{field}"


def string_literals(path) -> list[str]:
    """The string literals of a C++ source, comments and character literals skipped."""
    token = re.compile(r'"((?:[^"\\\n]|\\.)*)"|//[^\n]*|/\*.*?\*/|\'(?:[^\'\\\n]|\\.)\'', re.S)
    return [m.group(1) for m in token.finditer(path.read_text()) if m.group(1) is not None]


def test_transport_sources_take_keys_and_fields_from_the_header(contract):
    written = {f for model in ("ObjectPose", "ComponentStatus") for f in contract["messages"][model]["fields"]}
    fragments = {part for pattern in contract["keys"].values() for part in re.split(r"\{\w+\}", pattern) if part}
    assert written and fragments
    for path in TRANSPORT_SOURCES:
        literals = string_literals(path)
        assert literals, path
        assert not written.intersection(literals), f"{path.name} spells a message field itself, use contract.hpp"
        spelled = [lit for lit in literals for frag in fragments if frag in lit]
        assert not spelled, f"{path.name} spells a key expression itself ({spelled}), use contract.hpp"
