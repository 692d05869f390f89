"""The tag map: which AprilTag (tag36h11) sits where on which object, as the perception sidecar reads it.

The map shipped with the package (``unopush/data/tags.json``, the same as ``deploy/tags.json``) covers
the built-in objects. ``unopush objects add`` writes a user-level copy (default
``$XDG_CONFIG_HOME/unopush/tags.json``, seeded from the shipped map) and ``unopush up --tags FILE``
hands a map to the sidecar. File format: docs/perception.md."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

from unopush.errors import ConfigError
from unopush.paths import user_config_dir
from unopush.service.model_store import atomic_write_bytes

SCHEMA = 1
FAMILY = "tag36h11"


def shipped_tag_map_path() -> Path:
    """The shipped map as a file (the package is installed as files, as pip does: never from a zip)."""
    return Path(str(resources.files("unopush").joinpath("data", "tags.json")))


def user_tag_map_path() -> Path:
    return user_config_dir() / "tags.json"


def default_tag_map_path() -> Path:
    """The map `unopush up` hands the sidecar without ``--tags``: the user's map once ``objects add``
    wrote one, else the shipped map."""
    user = user_tag_map_path()
    return user if user.is_file() else shipped_tag_map_path()


def read_tag_map(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read the tag map {path}: {exc.strerror}") from exc
    except ValueError as exc:
        raise ConfigError(f"the tag map {path} is not valid JSON: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA or doc.get("family") != FAMILY \
            or not isinstance(doc.get("tags"), list):
        raise ConfigError(f"the tag map {path} is not a schema {SCHEMA} {FAMILY} map with a tags list")
    return doc


def upsert_tag(doc: dict[str, Any], entry: dict[str, Any]) -> tuple[dict[str, Any], str]:
    """``doc`` with ``entry`` added or replacing the entries of the same object (a spec places one tag);
    refused (ConfigError)
    when another object already carries the tag id (the sidecar could not tell the two apart).
    Returns the new map and "added" or "updated"."""
    others = [t for t in doc["tags"] if t.get("object") != entry["object"]]
    clash = [t["object"] for t in others if t.get("id") == entry["id"]]
    if clash:
        raise ConfigError(f"tag id {entry['id']} is already on object {clash[0]!r} in the tag map: give "
                          f"{entry['object']!r} another tag.id")
    action = "updated" if len(others) < len(doc["tags"]) else "added"
    tags = sorted([*others, entry], key=lambda t: t["id"])
    return {**doc, "tags": tags}, action


def write_tag_map(path: Path, doc: dict[str, Any]) -> None:
    """Atomically (temp file, fsync, rename): a sidecar starting meanwhile reads the old or the new map."""
    atomic_write_bytes(path, (json.dumps(doc, indent=2) + "\n").encode())
