"""User paths resolve against the working directory; defaults live in the XDG user folders."""

from __future__ import annotations

from pathlib import Path

from unopush import paths
from unopush.service.main import default_dirs


def test_user_paths_are_relative_to_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert paths.user_path("my.json") == tmp_path / "my.json"
    assert paths.user_path("/abs/x") == Path("/abs/x")


def test_store_and_runs_default_to_the_user_data_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert paths.default_store_dir() == tmp_path / "data" / "unopush" / "models"
    assert default_dirs(None) == {"store_dir": str(tmp_path / "data" / "unopush" / "models"),
                                  "runs_dir": str(tmp_path / "data" / "unopush" / "runs")}
    monkeypatch.setenv("XDG_DATA_HOME", "relative")  # invalid per the XDG spec: ignored
    monkeypatch.setenv("HOME", str(tmp_path))
    assert paths.user_data_dir() == tmp_path / ".local" / "share" / "unopush"


def test_a_service_config_file_that_places_the_store_keeps_it(tmp_path):
    config = tmp_path / "service.json"
    config.write_text('{"store_dir": "/var/lib/unopush/models"}')
    assert set(default_dirs(str(config))) == {"runs_dir"}
