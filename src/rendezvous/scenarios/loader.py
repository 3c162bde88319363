"""Loading scenario files and presets."""

from __future__ import annotations

import re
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
        text = " ".join(str(data.get("description") or "").split())
        first = re.split(r"(?<!Sec)(?<!Fig)(?<!Eq)(?<!Tab)\.\s", text)[0]
        out[p.stem] = first if first.endswith(".") or first == text else first + "."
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
        if path.is_dir():
            raise ScenarioError(f"{source} is a folder, not a scenario file")
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            raise ScenarioError(f"{label}: not a text (UTF-8) file") from None
        except OSError as exc:
            raise ScenarioError(f"{label}: cannot read: {exc.strerror or exc}") from None
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark else ""
            raise ScenarioError(f"{label}: not valid YAML{where}: {getattr(exc, 'problem', exc)}") from None
    if data is None:
        raise ScenarioError(f"{label}: the scenario is empty")
    if overrides and isinstance(data, dict):
        data = apply_overrides(data, overrides, label)
    if base is not None and isinstance(data, dict):
        robots = data.get("robots")
        dep = robots.get("deployment") if isinstance(robots, dict) else None
        f = dep.get("file") if isinstance(dep, dict) else None
        if isinstance(f, str) and f and not Path(f).is_absolute():
            dep["file"] = str((base / f).resolve())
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
