"""The tag map shipped as package data is deploy/tags.json; the user map is written atomically."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from unopush import tagmap
from unopush.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]


def test_the_shipped_map_is_deploy_tags_json():
    shipped = tagmap.read_tag_map(tagmap.shipped_tag_map_path())
    assert shipped == json.loads((REPO / "deploy" / "tags.json").read_text())


def test_up_uses_the_user_map_once_it_exists(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert tagmap.default_tag_map_path() == tagmap.shipped_tag_map_path()
    doc = tagmap.read_tag_map(tagmap.shipped_tag_map_path())
    tagmap.write_tag_map(tagmap.user_tag_map_path(), doc)
    assert tagmap.default_tag_map_path() == tmp_path / "unopush" / "tags.json"
    assert not list((tmp_path / "unopush").glob(".*.tmp"))  # the temp file was renamed into place


def test_a_file_that_is_no_tag_map_is_refused(tmp_path):
    bad = tmp_path / "tags.json"
    bad.write_text('{"schema": 1, "family": "tag25h9", "tags": []}')
    with pytest.raises(ConfigError, match="tag36h11"):
        tagmap.read_tag_map(bad)
