"""Loading scenario files and presets."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import yaml

from ..errors import ScenarioError, did_you_mean
from .config import Scenario, parse_scenario

__all__ = ["load_scenario", "list_presets", "preset_path", "PRESET_DIR"]

PRESET_DIR = Path(str(resources.files("rendezvous") / "scenarios" / "presets"))


def list_presets() -> dict[str, str]:
    """Preset names and their one-line descriptions."""
    out = {}
    for p in sorted(PRESET_DIR.glob("*.yaml")):
        data = yaml.safe_load(p.read_text()) or {}
        out[p.stem] = str(data.get("description", "")).strip().splitlines()[0] if data.get("description") else ""
    return out


def preset_path(name: str) -> Path:
    p = PRESET_DIR / f"{name}.yaml"
    if not p.exists():
        raise ScenarioError(
            f"no scenario file or preset named {name!r}{did_you_mean(name, list_presets())}; "
            "`rendezvous presets` lists the presets"
        )
    return p


def load_scenario(source, overrides: dict | None = None) -> Scenario:
    """Load a scenario from a YAML file path, a preset name or a mapping.

    Relative ``deployment.file`` paths are resolved against the scenario file's folder.
    ``overrides`` maps dotted keys to values (``{"robots.count": 20}``).
    """
    base = None
    if isinstance(source, Scenario):
        data = source.resolved()
        label = source.name
    elif isinstance(source, dict):
        data, label = dict(source), "scenario"
    else:
        path = Path(source)
        if not path.exists():
            if path.suffix in (".yaml", ".yml") or "/" in str(source):
                raise ScenarioError(f"scenario file not found: {path}")
            path = preset_path(str(source))
        label = path.name
        base = path.parent
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark else ""
            raise ScenarioError(f"{label}: not valid YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if data is None:
        raise ScenarioError(f"{label}: the scenario is empty")
    if overrides:
        data = apply_overrides(data, overrides, label)
    if base is not None and isinstance(data, dict):
        dep = (data.get("robots") or {}).get("deployment") or {}
        if isinstance(dep, dict) and dep.get("file") and not Path(dep["file"]).is_absolute():
            dep["file"] = str((base / dep["file"]).resolve())
    return parse_scenario(data, label)


def apply_overrides(data: dict, overrides: dict, label: str = "scenario") -> dict:
    """Set dotted keys (``robots.count``) in a nested mapping, copying as it goes."""
    import copy

    out = copy.deepcopy(data)
    for key, value in overrides.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            nxt = node.get(p)
            if nxt is None:
                nxt = node[p] = {}
            if not isinstance(nxt, dict):
                raise ScenarioError(f"{label}: cannot set '{key}': '{p}' is not a section")
            node = nxt
        node[parts[-1]] = value
    return out
