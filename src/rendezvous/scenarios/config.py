"""Scenario files: validated configuration models.

A scenario is a YAML file (or a preset name).  Every section is a strict model: an
unknown key, a wrong type or an out-of-range value is an error with one clear message,
with a "did you mean" hint for misspelled keys.

Example (the Scenario 2 preset with M = 3)::

    name: scenario2_m3
    seed: 0
    arena: {x: [-1.5, 1.5], y: [-1.5, 1.5]}
    robots:
      count: 30
      max_speed: 0.1        # S_m, m/s
      sensing_range: 0.8    # S_R, m
      deployment: {kind: uniform, min_separation: 0.15}
    leaders: {count: 3, selection: optimal, min_group_size: 6, max_group_size: 45}
    controller: {name: hierarchical, safe_range: 0.4}
    merge_radius: 0.1       # eps, m
    dt: 0.033               # s (R1)
    k_max: 1000
"""

from __future__ import annotations

import inspect
import typing
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import ScenarioError, did_you_mean

__all__ = [
    "Scenario",
    "ArenaConfig",
    "DeploymentConfig",
    "RobotsConfig",
    "LeadersConfig",
    "ControllerConfig",
    "SensingConfig",
    "OutputConfig",
    "parse_scenario",
    "format_validation_error",
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ArenaConfig(_Strict):
    """Rectangular arena ``x`` in ``[x0, x1]``, ``y`` in ``[y0, y1]`` (metres)."""

    x: tuple[float, float] = (-1.5, 1.5)
    y: tuple[float, float] = (-1.5, 1.5)

    @model_validator(mode="after")
    def _ordered(self):
        if not (self.x[0] < self.x[1] and self.y[0] < self.y[1]):
            raise ValueError("arena bounds must be increasing: x: [x0, x1], y: [y0, y1]")
        return self


class DeploymentConfig(_Strict):
    """Initial positions.

    ``kind``: ``uniform`` (seeded, redrawn until connected), ``grid`` (jittered grid),
    ``explicit`` (``positions``), ``file`` (CSV or ``.npy`` at ``file``, relative to the
    scenario file).
    """

    kind: Literal["uniform", "grid", "explicit", "file"] = "uniform"
    positions: list[tuple[float, float]] | None = None
    file: str | None = None
    min_separation: float = Field(0.0, ge=0.0)
    spacing: float | None = Field(None, gt=0.0)
    jitter: float = Field(0.0, ge=0.0)
    max_tries: int = Field(10000, ge=1)

    @model_validator(mode="after")
    def _consistent(self):
        if self.kind == "explicit" and not self.positions:
            raise ValueError("deployment kind 'explicit' needs 'positions: [[x, y], ...]'")
        if self.kind == "file" and not self.file:
            raise ValueError("deployment kind 'file' needs 'file: path.csv' (or .npy)")
        if self.kind == "grid" and self.spacing is None:
            raise ValueError("deployment kind 'grid' needs 'spacing'")
        if self.kind not in ("explicit",) and self.positions is not None:
            raise ValueError(f"'positions' is only read with kind 'explicit', not {self.kind!r}")
        return self


class RobotsConfig(_Strict):
    count: int | None = Field(None, ge=1)
    max_speed: float = Field(0.1, gt=0.0, description="S_m in m/s")
    sensing_range: float = Field(0.8, gt=0.0, description="S_R in m")
    deployment: DeploymentConfig = DeploymentConfig()

    @model_validator(mode="after")
    def _count(self):
        d = self.deployment
        if d.kind == "explicit":
            if self.count is not None and self.count != len(d.positions):
                raise ValueError(
                    f"robots.count is {self.count} but {len(d.positions)} positions are given"
                )
        elif d.kind != "file" and self.count is None:
            raise ValueError(f"robots.count is required for deployment kind {d.kind!r}")
        return self


class LeadersConfig(_Strict):
    """Leaders ``D``: explicit ``ids`` or ``count`` M with a ``selection`` rule.

    ``selection``: ``optimal`` (Algorithm 3, Eq. 9-12, with ``min_group_size`` ``L_m``,
    ``max_group_size`` ``U_m``, ``max_tree_distance`` ``T_D``), ``random`` (uniform
    M-subset, seeded).
    """

    ids: list[int] | None = None
    count: int | None = Field(None, ge=1)
    selection: Literal["optimal", "random"] = "optimal"
    method: Literal["auto", "brute_force", "exact"] = "auto"
    min_group_size: int = Field(1, ge=1)
    max_group_size: int | None = Field(None, ge=1)
    max_tree_distance: float | None = Field(None, gt=0.0)
    candidates: list[int] | None = None

    @model_validator(mode="after")
    def _one(self):
        if (self.ids is None) == (self.count is None):
            raise ValueError("leaders needs exactly one of 'ids: [..]' or 'count: M'")
        if self.max_group_size is not None and self.max_group_size < self.min_group_size:
            raise ValueError(
                f"max_group_size {self.max_group_size} < min_group_size {self.min_group_size}"
            )
        return self


class ControllerConfig(BaseModel):
    """``name`` (registered name or ``package.module:Class``) plus its parameters."""

    model_config = ConfigDict(extra="allow", frozen=True)
    name: str = "hierarchical"

    @property
    def params(self) -> dict[str, Any]:
        return dict(self.model_extra or {})


class SensingConfig(_Strict):
    """``frames``: ``aligned`` or ``random`` local frames (the result must not change).

    ``strict_range``: a tracked robot beyond ``S_R`` becomes unobservable (R13 option).

    ``model``: ``exact`` relative positions (default); ``noisy`` with seeded Gaussian
    ``range_std`` (m) and ``bearing_std`` (rad); ``bearing_only`` (bearings plus an
    ``eps`` proximity detector), where ``bearing_blocking`` names how Algorithm 2's
    blocking test is made: ``wait_for_merge`` (default: a parent waits until its children
    are within ``eps``) or ``ssr_proximity`` (a binary detector at ``SSR``).  See
    :mod:`rendezvous.sensing`.
    """

    model: Literal["exact", "noisy", "bearing_only"] = "exact"
    frames: Literal["aligned", "random"] = "aligned"
    strict_range: bool = False
    range_std: float = Field(0.0, ge=0.0, description="noisy: range noise std (m)")
    bearing_std: float = Field(0.0, ge=0.0, description="noisy: bearing noise std (rad)")
    bearing_blocking: Literal["wait_for_merge", "ssr_proximity"] | None = None

    @model_validator(mode="after")
    def _model_params(self):
        if self.model != "noisy" and (self.range_std or self.bearing_std):
            raise ValueError("range_std and bearing_std are only read with model 'noisy'")
        if self.model != "bearing_only" and self.bearing_blocking is not None:
            raise ValueError("bearing_blocking is only read with model 'bearing_only'")
        return self

    def to_model(self):
        """The :class:`rendezvous.sensing.SensingModel` the engine builds its sensor from."""
        from ..sensing import SensingModel

        return SensingModel(
            model=self.model,
            range_std=self.range_std,
            bearing_std=self.bearing_std,
            bearing_blocking=self.bearing_blocking or "wait_for_merge",
        )


class OutputConfig(_Strict):
    """``record``: ``full`` keeps the trajectory, ``summary`` only per-step scalars."""

    record: Literal["full", "summary"] = "full"
    figures: bool = True


class Scenario(_Strict):
    name: str = "scenario"
    description: str = ""
    seed: int = Field(0, ge=0)
    arena: ArenaConfig = ArenaConfig()
    robots: RobotsConfig
    leaders: LeadersConfig
    controller: ControllerConfig = ControllerConfig()
    sensing: SensingConfig = SensingConfig()
    merge_radius: float = Field(0.1, gt=0.0, description="eps in m")
    dt: float = Field(0.033, gt=0.0, description="time step in s (R1)")
    k_max: int = Field(1000, ge=1)
    output: OutputConfig = OutputConfig()

    def resolved(self) -> dict[str, Any]:
        """The full configuration with every default filled in (JSON/YAML friendly)."""
        return self.model_dump(mode="json")


# --------------------------------------------------------------------- validation --
def _field_model(model: type[BaseModel], name: str):
    field = model.model_fields.get(name)
    if field is None:
        return None
    ann = field.annotation
    for cand in (ann, *typing.get_args(ann)):
        if isinstance(cand, type) and issubclass(cand, BaseModel):
            return cand
    return None


def _model_at(loc: tuple) -> type[BaseModel] | None:
    model: type[BaseModel] | None = Scenario
    for part in loc:
        if model is None or not isinstance(part, str):
            return model if isinstance(part, int) else None
        model = _field_model(model, part)
    return model


def format_validation_error(exc: ValidationError, source: str = "scenario") -> str:
    """One readable line for the first problem (and how many more there are)."""
    errors = exc.errors()
    first = errors[0]
    loc = tuple(first["loc"])
    where = ".".join(str(p) for p in loc) or "(top level)"
    if first["type"] == "extra_forbidden":
        parent = _model_at(loc[:-1])
        hint = did_you_mean(str(loc[-1]), parent.model_fields) if parent else ""
        msg = f"{source}: unknown key '{where}'{hint}"
    elif first["type"] == "missing":
        msg = f"{source}: missing required key '{where}'"
    else:
        text = first["msg"].removeprefix("Value error, ")
        got = first.get("input")
        shown = "" if isinstance(got, (dict, list)) or got is None else f" (got {got!r})"
        msg = f"{source}: {where}: {text}{shown}" if loc else f"{source}: {text}"
    if len(errors) > 1:
        msg += f" [and {len(errors) - 1} more problem(s)]"
    return msg


def parse_scenario(data: Any, source: str = "scenario") -> Scenario:
    """Validate a mapping into a :class:`Scenario`, raising :class:`ScenarioError`."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a mapping of keys, got {type(data).__name__}")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc, source)) from None
    check_controller_params(scenario.controller, source)
    return scenario


def check_controller_params(cfg: ControllerConfig, source: str = "scenario") -> None:
    """Unknown controller parameters are errors too (no ``**kwargs`` swallowing typos)."""
    from ..controllers import get_controller_class

    cls = get_controller_class(cfg.name)
    sig = inspect.signature(cls.__init__)
    accepted = [p for p in sig.parameters if p != "self"]
    has_var_kw = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    for key in cfg.params:
        if key not in accepted and not has_var_kw:
            raise ScenarioError(
                f"{source}: unknown key 'controller.{key}' for controller {cfg.name!r}"
                f"{did_you_mean(key, accepted + ['name'])}; it takes: {', '.join(accepted)}"
            )
    required = [
        p.name
        for p in sig.parameters.values()
        if p.name != "self" and p.default is p.empty and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)
    ]
    missing = [p for p in required if p not in cfg.params]
    if missing:
        raise ScenarioError(
            f"{source}: controller {cfg.name!r} needs 'controller.{missing[0]}'"
        )
