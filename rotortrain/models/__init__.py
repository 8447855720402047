"""Bundled models (TOML files beside this module), each with its provenance."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from rotortrain.common import ModelError, load_file, loads
from rotortrain.common.source import path_kind


def bundled_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir()
                  if p.name.endswith(".toml"))


def load_bundled(name: str):
    ref = resources.files(__name__) / f"{name}.toml"
    if not ref.is_file():
        raise ModelError(f"no bundled model named {name!r} (bundled: {', '.join(bundled_names())})")
    return loads(ref.read_text(encoding="utf-8"), source=f"bundled:{name}")


def load_model(name_or_path):
    """A path to an existing file is read; anything else must be a bundled name. A path
    that exists but is not a regular file (a directory, /dev/null, a FIFO) is refused by
    what it is (``common.source``), unless its name is a bundled model's."""
    if not str(name_or_path).strip():
        raise ModelError("no model given: the model name is empty (give a .toml file or a "
                         f"bundled name: {', '.join(bundled_names())})")
    path, name = Path(name_or_path), str(name_or_path)
    try:
        regular = path.is_file()
    except (OSError, ValueError) as exc:   # e.g. a name longer than the system allows
        raise ModelError(f"cannot use {name[:60]!r}{'...' if len(name) > 60 else ''} as a "
                         f"model file: {getattr(exc, 'strerror', None) or exc}") from None
    if regular:
        return load_file(path)
    looks_like_path = name.endswith((".toml", ".json")) or "/" in name
    if not looks_like_path and name in bundled_names():
        return load_bundled(name)
    if looks_like_path or path_kind(path) is not None:
        return load_file(path)          # names what the path is, or "no such model file"
    raise ModelError(f"{name[:60]!r}{'...' if len(name) > 60 else ''} is neither a model file "
                     "nor a bundled model "
                     f"(bundled: {', '.join(bundled_names())})")
