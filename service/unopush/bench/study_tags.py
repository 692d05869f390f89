"""The tag map a study's perception sidecar reads: the default map plus the tags of the spec files the
study pushes. Without it the sidecar knows only the built-in objects' tags, so a generated object is
never seen and every perception run on it aborts ("the service never saw ...")."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from unopush.tagmap import default_tag_map_path, read_tag_map, upsert_tag, write_tag_map


def study_tag_map(objects: Iterable[str], folder: Path) -> Path | None:
    """``folder/tags.json``: the default tag map with the tag of every spec file among ``objects``
    (built-in names need nothing); None when there is no spec file. A spec whose tag id another
    object already carries is refused (ConfigError), as ``unopush objects add`` refuses it."""
    specs = [obj for obj in objects if str(obj).endswith(".json")]
    if not specs:
        return None
    from unopush_sim.onboarding import tag_entry
    from unopush_sim.spec import load_spec_file

    doc = read_tag_map(default_tag_map_path())
    for spec_file in specs:
        doc, _ = upsert_tag(doc, tag_entry(load_spec_file(Path(spec_file))))
    path = Path(folder) / "tags.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_tag_map(path, doc)
    return path
