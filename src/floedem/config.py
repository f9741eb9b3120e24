"""Run configuration: TOML files, one section per process, validated before a run starts.

Sections (units SI; time in days and hours where the key says so):

- ``[run]``: scenario (channel, vortex, jam, bohai-example), preset (channel: table1, ca-0.0015),
  neighbour search and skin;
- ``[time]``: days simulated and the time step ("auto" = T_bc/20 of Eq. 10, "paper", or s);
- ``[ice]``, ``[contact]``, ``[plasticity]``, ``[drag]``: physical parameters
  (:mod:`floedem.parameters`, defaults from the paper's Table 1);
- ``[forcing]``: wind, current, Coriolis and tilt of the scenario;
- ``[domain]``: geometry and initial ice of the scenario (extra walls:
  ``[[domain.extra_walls]]``);
- ``[output]``: output file and interval, optional gridded fields, checkpoints.

:func:`default_config` gives the complete resolved configuration of a scenario (what
``floedem show-config`` prints); :func:`load_config` reads a file, applies ``section.key=value``
overrides and validates everything, raising :class:`ConfigError` with one line per problem.
"""

from __future__ import annotations

import copy
import math
import tomllib
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tomlkit
from pydantic import BaseModel, Field, ValidationError, field_validator

from floedem.errors import InputError, StabilityError
from floedem.parameters import (
    ContactParameters,
    DragParameters,
    IceParameters,
    ModelParameters,
    PlasticityParameters,
)
from floedem.scenarios.bohai import BohaiDomain, BohaiForcing, bohai
from floedem.scenarios.channel import (
    CHANNEL_PRESETS,
    ChannelDomain,
    ChannelForcing,
    channel,
    preset_parameters,
)
from floedem.scenarios.common import DAY, Scenario, Settings
from floedem.scenarios.jam import JamDomain, JamForcing, jam, jam_parameters
from floedem.scenarios.vortex import VortexDomain, VortexForcing, vortex


class ConfigError(InputError):
    """One or more problems in a configuration; ``problems`` lists them, one per line."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class RunSettings(Settings):
    """What to run."""

    scenario: Literal["channel", "vortex", "jam", "bohai-example"] = Field(
        description="Scenario to run."
    )
    preset: str | None = Field(None, description="Channel preset: table1 or ca-0.0015.")
    search: Literal["cells", "direct"] = Field(
        "cells", description="Neighbour search: cell list (O(N)) or direct (the paper's O(N^2))."
    )
    skin: float | None = Field(
        None, gt=0, description="Verlet skin (m); unset: 0.1 of the largest diameter."
    )


class TimeSettings(Settings):
    """How long, and with which time step."""

    days: float = Field(gt=0, description="Simulated time (days).")
    time_step: Literal["auto", "paper"] | float = Field(
        "auto", description="'auto' (T_bc/20, Eq. 10), 'paper' (the paper's), or seconds."
    )
    batch_steps: int = Field(
        1000, ge=1, description="Steps run in compiled code between checks from Python."
    )

    @field_validator("time_step")
    @classmethod
    def _positive(cls, value):
        if isinstance(value, float) and not (math.isfinite(value) and value > 0):
            raise ValueError("must be 'auto', 'paper' or a finite number of seconds > 0")
        return value


class OutputSettings(Settings):
    """Where and how often to write."""

    path: str = Field(description="Particle output, NetCDF.")
    interval_hours: float = Field(gt=0, description="Hours between snapshots.")
    grid_spacing: float | None = Field(
        None,
        gt=0,
        description="Cell size (m) of gridded output (PATH stem + '_grid.nc'); unset: none.",
    )
    checkpoint_interval_hours: float | None = Field(
        24.0, gt=0, description="Hours of simulated time between checkpoints; unset: none."
    )
    checkpoint_path: str | None = Field(
        None, description="Checkpoint file; unset: PATH stem + '.checkpoint.npz'."
    )

    @property
    def checkpoint_file(self) -> Path:
        """The checkpoint file's path."""
        if self.checkpoint_path:
            return Path(self.checkpoint_path)
        return Path(self.path).with_suffix(".checkpoint.npz")

    @property
    def grid_file(self) -> Path:
        """The gridded output's path."""
        path = Path(self.path)
        return path.with_name(path.stem + "_grid.nc")


@dataclass(frozen=True)
class ScenarioSchema:
    """How a scenario is configured: its settings models, defaults and builder."""

    domain: type[Settings]
    forcing: type[Settings]
    builder: object
    days: float
    interval_hours: float


SCHEMAS: dict[str, ScenarioSchema] = {
    "channel": ScenarioSchema(ChannelDomain, ChannelForcing, channel, 11.9, 2.4),
    "vortex": ScenarioSchema(VortexDomain, VortexForcing, vortex, 5.0, 6.0),
    "jam": ScenarioSchema(JamDomain, JamForcing, jam, 3.0, 2.4),
    "bohai-example": ScenarioSchema(BohaiDomain, BohaiForcing, bohai, 3.0, 3.0),
}

PHYSICS_SECTIONS: dict[str, type[BaseModel]] = {
    "ice": IceParameters,
    "contact": ContactParameters,
    "plasticity": PlasticityParameters,
    "drag": DragParameters,
}

SECTION_ORDER = (
    "run",
    "time",
    "ice",
    "contact",
    "plasticity",
    "drag",
    "forcing",
    "domain",
    "output",
)


@dataclass(frozen=True)
class Config:
    """A validated configuration."""

    run: RunSettings
    time: TimeSettings
    parameters: ModelParameters
    forcing: Settings
    domain: Settings
    output: OutputSettings

    def as_dict(self) -> dict:
        """Plain dict with every section (unset optional values left out)."""
        physics = self.parameters.model_dump()
        data = {
            "run": self.run.model_dump(),
            "time": self.time.model_dump(),
            **{name: physics[name] for name in PHYSICS_SECTIONS},
            "forcing": self.forcing.model_dump(),
            "domain": self.domain.model_dump(),
            "output": self.output.model_dump(),
        }
        return _drop_none(data)

    def to_toml(self) -> str:
        """The configuration as a commented TOML document that :func:`load_config` reads back."""
        return to_toml(self.as_dict(), self.run.scenario)

    def build(self) -> Scenario:
        """Build the scenario; a time step that is unstable for it is a :class:`ConfigError`."""
        schema = SCHEMAS[self.run.scenario]
        kwargs = {
            "days": self.time.days,
            "output_interval": self.output.interval_hours * 3600.0,
            "dt": None if self.time.time_step == "auto" else self.time.time_step,
            "search": self.run.search,
            "skin": self.run.skin,
            "parameters": self.parameters,
            "domain": self.domain,
            "forcing": self.forcing,
        }
        if self.run.scenario == "channel":
            kwargs["preset"] = self.run.preset or "table1"
        if self.run.scenario in ("jam", "bohai-example") and kwargs["dt"] == "paper":
            raise ConfigError(
                [
                    f"time.time_step: 'paper' — the {self.run.scenario} case is not in the "
                    "paper; use 'auto' or seconds"
                ]
            )
        try:
            case = schema.builder(**kwargs)
            if case.dt is not None:
                case.model.check_time_step(case.dt, warn=False)
        except StabilityError as exc:
            raise ConfigError([f"time.time_step: {self.time.time_step!r} — {exc}"]) from None
        except InputError as exc:
            raise ConfigError([str(exc)]) from None
        return case


def _drop_none(value):
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [_drop_none(v) for v in value]
    return value


def default_config(scenario: str, preset: str | None = None) -> dict:
    """The complete default configuration of a scenario (and preset), as a dict."""
    if scenario not in SCHEMAS:
        raise ConfigError([f"run.scenario: {scenario!r} — allowed: {', '.join(SCHEMAS)}"])
    schema = SCHEMAS[scenario]
    if scenario == "channel":
        preset = preset or "table1"
        if preset not in CHANNEL_PRESETS:
            raise ConfigError([f"run.preset: {preset!r} — allowed: {', '.join(CHANNEL_PRESETS)}"])
        parameters = preset_parameters(preset)
        spec = CHANNEL_PRESETS[preset]
        domain = schema.domain(
            bell_mouth_length=spec["bell_mouth_length"], narrow_length=spec["narrow_length"]
        )
    elif preset is not None:
        raise ConfigError([f"run.preset: {preset!r} — only the channel scenario has presets"])
    else:
        parameters = ModelParameters()
        domain = schema.domain()
    if scenario == "jam":
        parameters = jam_parameters(bank_friction=0.0, wind_speed=schema.forcing().wind_speed)
    physics = parameters.model_dump()
    data = {
        "run": {"scenario": scenario, **({"preset": preset} if preset else {})},
        "time": {"days": schema.days, "time_step": "auto"},
        **{name: physics[name] for name in PHYSICS_SECTIONS},
        "forcing": schema.forcing().model_dump(),
        "domain": domain.model_dump(),
        "output": {"path": f"{scenario}.nc", "interval_hours": schema.interval_hours},
    }
    return _drop_none(data)


def _merge(base: dict, update: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def parse_override(text: str) -> tuple[list[str], object]:
    """``section.key=value`` to (path, value); the value is read as TOML, else as a string."""
    if "=" not in text:
        raise ConfigError([f"--set {text!r}: expected section.key=value"])
    key, raw = text.split("=", 1)
    path = [p.strip() for p in key.strip().split(".")]
    if len(path) < 2 or not all(path):
        raise ConfigError([f"--set {text!r}: the key must be section.key, e.g. time.days=2"])
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


def _format_errors(section: str, exc: ValidationError) -> list[str]:
    problems = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in (section, *err["loc"]))
        value = err.get("input")
        shown = "" if isinstance(value, dict) else f" = {value!r}"
        message = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            message = "unknown key"
        problems.append(f"{loc}{shown}: {message}")
    return problems


NONE = "none"
"""A value of "none" unsets an optional key (TOML has no null)."""


def _unset_none(model: type[BaseModel], values: dict) -> dict:
    """Replace "none" by None for the model's optional keys (those that accept None)."""
    out = dict(values)
    for key, value in values.items():
        info = model.model_fields.get(key)
        if info is None or not (isinstance(value, str) and value.lower() == NONE):
            continue
        if type(None) in typing.get_args(info.annotation):
            out[key] = None
    return out


def load_config(source: str | Path | dict, overrides: Sequence[str] = ()) -> Config:
    """Read, merge over the scenario's defaults, apply overrides and validate a configuration.

    ``source`` is a TOML file or an already-parsed dict; it must name ``run.scenario``.
    Raises :class:`ConfigError` listing every problem found.
    """
    if isinstance(source, dict):
        data = copy.deepcopy(source)
        origin = "config"
    else:
        path = Path(source)
        origin = str(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError([f"{origin}: no such file"]) from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError([f"{origin}: not valid TOML: {exc}"]) from None
        except OSError as exc:
            raise ConfigError([f"{origin}: cannot be read: {exc.strerror or exc}"]) from None
    for text in overrides:
        keys, value = parse_override(text)
        node = data
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise ConfigError([f"--set {text!r}: {k} is not a section"])
        node[keys[-1]] = value
    problems = [
        f"{name}: unknown section; allowed: {', '.join(SECTION_ORDER)}"
        for name in data
        if name not in SECTION_ORDER
    ]
    run = data.get("run", {})
    if not isinstance(run, dict):
        raise ConfigError([*problems, f"run: must be a section (a table), got {run!r}"])
    if not isinstance(run.get("scenario", ""), str):
        raise ConfigError([f"run.scenario = {run['scenario']!r}: allowed: {', '.join(SCHEMAS)}"])
    if "scenario" not in run:
        raise ConfigError([*problems, f"run.scenario: missing; allowed: {', '.join(SCHEMAS)}"])
    defaults = default_config(run["scenario"], run.get("preset"))
    merged = _merge(defaults, {k: v for k, v in data.items() if k in SECTION_ORDER})
    schema = SCHEMAS[run["scenario"]]
    sections: dict[str, object] = {}
    models: dict[str, type[BaseModel]] = {
        "run": RunSettings,
        "time": TimeSettings,
        **PHYSICS_SECTIONS,
        "forcing": schema.forcing,
        "domain": schema.domain,
        "output": OutputSettings,
    }
    for name, model in models.items():
        value = merged.get(name, {})
        if not isinstance(value, dict):
            problems.append(f"{name}: must be a section (a table), got {value!r}")
            continue
        try:
            sections[name] = model(**_unset_none(model, value))
        except ValidationError as exc:
            problems.extend(_format_errors(name, exc))
    if not problems:
        try:
            parameters = ModelParameters(**{k: sections[k] for k in PHYSICS_SECTIONS})
        except ValidationError as exc:
            problems.extend(_format_errors("parameters", exc))
    if not problems and run["scenario"] == "jam":
        wind = sections["forcing"].wind_speed
        if wind != 0.0 and parameters.drag.air_drag_coefficient == 0.0:
            problems.append(
                f"forcing.wind_speed = {wind}: the jam case has no air drag by default "
                "(drag.air_drag_coefficient = 0.0); set it too, e.g. 0.0015"
            )
    if not problems:
        concentration = getattr(sections["domain"], "concentration", None)
        n_max = parameters.ice.max_concentration
        if concentration is not None and concentration > n_max:
            problems.append(
                f"domain.concentration = {concentration}: must not exceed "
                f"ice.max_concentration = {n_max}"
            )
    if problems:
        raise ConfigError(problems)
    return Config(
        run=sections["run"],
        time=sections["time"],
        parameters=parameters,
        forcing=sections["forcing"],
        domain=sections["domain"],
        output=sections["output"],
    )


def to_toml(data: dict, scenario: str) -> str:
    """A commented TOML document: each key followed by its description and units."""
    schema = SCHEMAS[scenario]
    models: dict[str, type[BaseModel]] = {
        "run": RunSettings,
        "time": TimeSettings,
        **PHYSICS_SECTIONS,
        "forcing": schema.forcing,
        "domain": schema.domain,
        "output": OutputSettings,
    }
    doc = tomlkit.document()
    doc.add(
        tomlkit.comment(
            f"floedem configuration: scenario '{scenario}'. Units SI unless the key says otherwise."
        )
    )
    doc.add(tomlkit.comment("Run it with: floedem run THIS_FILE.toml"))
    for name in SECTION_ORDER:
        model = models[name]
        values = data.get(name, {})
        table = tomlkit.table()
        if model.__doc__:
            table.add(tomlkit.comment(model.__doc__.strip().splitlines()[0]))
        arrays = {}
        subtables = {}
        for key, info in model.model_fields.items():
            description = info.description or ""
            if key not in values:
                table.add(tomlkit.comment(f"{key} = (unset)  # {description}"))
                continue
            value = values[key]
            if isinstance(value, list) and value and isinstance(value[0], dict):
                arrays[key] = value
                continue
            if isinstance(value, dict):
                subtables[key] = _commented_table(_settings_model(info.annotation), value)
                continue
            if isinstance(value, tuple):
                value = list(value)
            item = tomlkit.item(value)
            item.comment(description)
            table.add(key, item)
        doc.add(name, table)
        for key, sub in subtables.items():
            table.add(key, sub)
        for key, rows in arrays.items():
            aot = tomlkit.aot()
            for row in rows:
                aot.append(
                    tomlkit.item(
                        {k: (list(map(list, v)) if k == "points" else v) for k, v in row.items()}
                    )
                )
            table.add(key, aot)
    return tomlkit.dumps(doc)


def _settings_model(annotation) -> type[BaseModel] | None:
    """The settings model in a field's annotation (``Model`` or ``Model | None``)."""
    for candidate in (annotation, *typing.get_args(annotation)):
        if isinstance(candidate, type) and issubclass(candidate, BaseModel):
            return candidate
    return None


def _commented_table(model: type[BaseModel] | None, values: dict):
    """A TOML sub-table of a nested settings model, each key with its description."""
    table = tomlkit.table()
    fields = model.model_fields if model is not None else {}
    if model is not None and model.__doc__:
        table.add(tomlkit.comment(model.__doc__.strip().splitlines()[0]))
    for key, info in fields.items():
        if key not in values:
            table.add(tomlkit.comment(f"{key} = (unset)  # {info.description or ''}"))
    for key, value in values.items():
        item = tomlkit.item(list(value) if isinstance(value, tuple) else value)
        if key in fields and fields[key].description:
            item.comment(fields[key].description)
        table.add(key, item)
    return table


__all__ = ["DAY", "Config", "ConfigError", "default_config", "load_config", "to_toml"]
