"""Scenario files, presets and turning a scenario into a run."""

from .config import Scenario, parse_scenario
from .loader import list_presets, load_scenario, preset_path

__all__ = ["Scenario", "parse_scenario", "load_scenario", "list_presets", "preset_path"]
