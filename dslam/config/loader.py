"""Loading, overriding, validating and writing configs.

``load_config(path, ["robots.1.stop=1900", "dataset.sim.world.seed=3"])`` reads YAML, resolves the
file's relative paths against its folder, applies dotted overrides (values parsed as YAML scalars, list
items addressed by index, paths relative to the current folder), and validates the result. Any problem
raises :class:`ConfigError` naming the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from dslam.config.schema import DslamConfig
from dslam.core.errors import ConfigError

PATH_KEYS = (
    "dataset.sim.trajectory",
    "dataset.sim.calib",
    "dataset.sim.times",
    "dataset.kitti.root",
    "dataset.gt",
    "dataset.kiss_icp.path",
)
NOT_PATHS = {"procedural"}


def _get_parent(tree: Any, dotted: str, create: bool) -> tuple[Any, str | int]:
    parts = dotted.split(".")
    node = tree
    for part in parts[:-1]:
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ConfigError(f"override {dotted}: no list item {part!r}")
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node or node[part] is None:
                if not create:
                    raise KeyError(part)
                node[part] = {}
            node = node[part]
        else:
            raise ConfigError(f"override {dotted}: {part!r} is not a section")
    last = parts[-1]
    if isinstance(node, list):
        if not last.isdigit() or int(last) >= len(node):
            raise ConfigError(f"override {dotted}: no list item {last!r}")
        return node, int(last)
    if not isinstance(node, dict):
        raise ConfigError(f"override {dotted}: parent is not a section")
    return node, last


def _resolve_path(value: Any, base: Path) -> Any:
    if isinstance(value, str) and value not in NOT_PATHS and not Path(value).is_absolute():
        return str((base / value).resolve())
    return value


def _path_key(key: str) -> bool:
    """Is ``key`` a path, either of the dataset or of a robot's own dataset (``robots.1.dataset...``)?"""
    parts = key.split(".")
    if len(parts) > 2 and parts[0] == "robots" and parts[1].isdigit():
        key = ".".join(parts[2:])
    return key in PATH_KEYS


def _resolve_paths(tree: dict, base: Path, only: set[str] | None = None) -> None:
    robots = tree.get("robots") if isinstance(tree.get("robots"), list) else []
    keys = list(PATH_KEYS) + [f"robots.{i}.{k}" for i, r in enumerate(robots) if isinstance(r, dict) and
                              isinstance(r.get("dataset"), dict) for k in PATH_KEYS]
    for key in keys:
        if only is not None and key not in only:
            continue
        try:
            node, last = _get_parent(tree, key, create=False)
        except (KeyError, ConfigError):
            continue
        if isinstance(node, dict) and last in node:
            node[last] = _resolve_path(node[last], base)


def apply_overrides(tree: dict, overrides: list[str]) -> dict:
    """Apply ``dotted.key=value`` overrides in place; values are parsed as YAML (numbers, bools, lists)."""
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"override {item!r}: expected dotted.key=value")
        try:
            value = yaml.safe_load(raw) if raw.strip() else ""
        except yaml.YAMLError as e:
            raise ConfigError(f"override {key}: value {raw!r} is not valid YAML: "
                              f"{getattr(e, 'problem', None) or str(e).splitlines()[0]}") from e
        node, last = _get_parent(tree, key, create=True)
        node[last] = value
        if _path_key(key):
            node[last] = _resolve_path(value, Path.cwd())
    return tree


def _format_validation(e: ValidationError) -> str:
    lines = []
    for err in e.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        lines.append(f"  {loc}: {msg}")
    return "invalid configuration:\n" + "\n".join(lines)


def validate(tree: dict) -> DslamConfig:
    try:
        return DslamConfig.model_validate(tree)
    except ValidationError as e:
        raise ConfigError(_format_validation(e)) from None


def load_config(path: str | Path, overrides: list[str] | None = None) -> DslamConfig:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ConfigError(f"cannot read config {path}: {e.strerror}") from e
    try:
        tree = yaml.safe_load(text)
    except yaml.YAMLError as e:
        where = getattr(e, "problem_mark", None)
        at = f" at line {where.line + 1}, column {where.column + 1}" if where is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"config {path} is not valid YAML{at}: {problem}") from e
    if tree is None:
        tree = {}
    if not isinstance(tree, dict):
        raise ConfigError(f"config {path}: the top level must be a mapping, got {type(tree).__name__}")
    _resolve_paths(tree, path.parent.resolve())
    apply_overrides(tree, overrides or [])
    return validate(tree)


def write_config(cfg: DslamConfig, path: str | Path) -> None:
    """Write the resolved config (every default filled in) as YAML."""
    Path(path).write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
