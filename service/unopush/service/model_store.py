"""Named push models on disk: one JSON file per model, written atomically (temp, fsync, rename).

A process killed during a save leaves its temp file (``.<name>.json.<random>.tmp``) behind, never a
half model: the rename is the commit. The service removes such temp files when it starts, once they
are older than ``STALE_TEMP_S`` (a save takes milliseconds; a younger one may belong to a save still
running in another process), and touches nothing else.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
import time
from pathlib import Path
from typing import Any

from unopush.errors import ModelError, ModelNotFound
from unopush.protocol import ModelSummary

NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]{1,64}$")
STORE_FORMAT = "unopush.store/1"
TEMP_GLOB = ".*.tmp"       # what atomic_write_bytes names its temp files
STALE_TEMP_S = 60.0        # a temp file this old is an orphan of a killed save


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` so that ``path`` holds either the old or the whole new content, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o644)
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def remove_stale_temp_files(folder: Path, older_than_s: float = STALE_TEMP_S) -> list[Path]:
    """Remove the temp files of ``atomic_write_bytes`` in ``folder`` older than ``older_than_s``
    (orphans of killed saves); return what was removed. Models and other files are never touched."""
    removed = []
    now = time.time()
    for path in Path(folder).glob(TEMP_GLOB):
        try:
            if path.is_file() and not path.is_symlink() and now - path.stat().st_mtime > older_than_s:
                path.unlink()
                removed.append(path)
        except OSError:  # gone meanwhile, or not ours to remove: leave it
            continue
    return removed


def checksum(model: dict[str, Any]) -> str:
    canonical = json.dumps(model, sort_keys=True, separators=(",", ":")).encode()
    return "sha256:" + hashlib.sha256(canonical).hexdigest()


class ModelStore:
    """Blocking file I/O: call from a worker thread in the service."""

    def __init__(self, root: Path):
        self.root = Path(root)

    def remove_stale_temp_files(self, older_than_s: float = STALE_TEMP_S) -> list[Path]:
        """Orphaned temp files of killed saves removed (the service calls this when it starts)."""
        return remove_stale_temp_files(self.root, older_than_s)

    def _path(self, name: str) -> Path:
        if not NAME_RE.match(name):
            raise ModelError(f"invalid model name {name!r} (letters, digits, _ . - ; at most 64)")
        return self.root / f"{name}.json"

    def save(self, name: str, model: dict[str, Any], summary: ModelSummary) -> ModelSummary:
        summary = summary.model_copy(update={"name": name, "checksum": checksum(model)})
        doc = {"format": STORE_FORMAT, "summary": summary.to_dict(), "model": model}
        atomic_write_bytes(self._path(name), json.dumps(doc).encode())
        return summary

    def load(self, name: str) -> tuple[ModelSummary, dict[str, Any]]:
        path = self._path(name)
        try:
            doc = json.loads(path.read_text())
        except FileNotFoundError as exc:
            raise ModelNotFound(f"no stored model named {name!r}") from exc
        except (OSError, ValueError) as exc:
            raise ModelError(f"stored model {name!r} is unreadable: {exc}") from exc
        if doc.get("format") != STORE_FORMAT:
            raise ModelError(f"stored model {name!r} has unknown format {doc.get('format')!r}")
        summary = ModelSummary.model_validate(doc["summary"])
        if checksum(doc["model"]) != summary.checksum:
            raise ModelError(f"stored model {name!r} fails its checksum")
        return summary, doc["model"]

    def exists(self, name: str) -> bool:
        return self._path(name).exists()

    def list(self) -> list[ModelSummary]:
        out = []
        for path in sorted(self.root.glob("*.json")):
            try:
                out.append(self.load(path.stem)[0])
            except ModelError:
                continue  # a foreign or broken file is not a model
        return out

    def remove(self, name: str) -> bool:
        path = self._path(name)
        if not path.exists():
            return False
        path.unlink()
        return True
