"""Run configuration: TOML files, one section per process, validated before a run starts.

Sections (units SI; time in days and hours where the key says so):

- ``[run]``: scenario and its preset (the registry :data:`floedem.scenarios.SCENARIOS`),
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
import dataclasses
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
    BondParameters,
    ContactParameters,
    DragParameters,
    IceParameters,
    ModelParameters,
    PlasticityParameters,
    Settings,
)
from floedem.refreezing import RefreezingSettings
from floedem.scenarios import SCENARIOS
from floedem.scenarios.common import Scenario
from floedem.thermodynamics import ThermodynamicsSettings
from floedem.units import DAY


class ConfigError(InputError):
    """One or more problems in a configuration; ``problems`` lists them, one per line."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class RunSettings(Settings):
    """What to run."""

    scenario: Literal[tuple(SCENARIOS)] = Field(description="Scenario to run.")
    preset: str | None = Field(
        None, description="Preset of the scenario (floedem scenarios lists them)."
    )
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
    wall_hours: float | None = Field(
        None,
        gt=0,
        description="Stop cleanly after this many hours of wall time, writing the checkpoint "
        "to resume from (floedem resume); unset: no limit.",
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
    overwrite: bool = Field(
        False,
        description="Replace outputs (particles, grid, checkpoint) that exist already; "
        "otherwise the run refuses to start.",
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


PHYSICS_SECTIONS: dict[str, type[BaseModel]] = {
    "ice": IceParameters,
    "contact": ContactParameters,
    "plasticity": PlasticityParameters,
    "drag": DragParameters,
    "bonds": BondParameters,
}

SECTION_ORDER = (
    "run",
    "time",
    "ice",
    "contact",
    "plasticity",
    "drag",
    "bonds",
    "thermodynamics",
    "refreezing",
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
    source_file: Path | None = None
    """The TOML file the configuration was read from (an input no output may replace)."""
    thermodynamics: ThermodynamicsSettings = dataclasses.field(
        default_factory=ThermodynamicsSettings
    )
    refreezing: RefreezingSettings = dataclasses.field(default_factory=RefreezingSettings)

    def as_dict(self) -> dict:
        """Plain dict with every section (unset optional values left out)."""
        physics = self.parameters.model_dump()
        data = {
            "run": self.run.model_dump(),
            "time": self.time.model_dump(),
            **{name: physics[name] for name in PHYSICS_SECTIONS},
            "thermodynamics": self.thermodynamics.model_dump(),
            "refreezing": self.refreezing.model_dump(),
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
        spec = SCENARIOS[self.run.scenario]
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
        if spec.presets:
            kwargs["preset"] = spec.preset_or_default(self.run.preset)
        if not spec.from_paper and kwargs["dt"] == "paper":
            raise ConfigError(
                [
                    f"time.time_step: 'paper' — the {self.run.scenario} case is not in the "
                    "paper; use 'auto' or seconds"
                ]
            )
        try:
            case = spec.builder(**kwargs)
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
    if scenario not in SCENARIOS:
        raise ConfigError([f"run.scenario: {scenario!r} — allowed: {', '.join(SCENARIOS)}"])
    spec = SCENARIOS[scenario]
    try:
        preset = spec.preset_or_default(preset)
    except InputError as exc:
        raise ConfigError([str(exc)]) from None
    parameters = spec.parameters(preset)
    domain = spec.domain(**spec.domain_defaults(preset))
    physics = parameters.model_dump()
    data = {
        "run": {"scenario": scenario, **({"preset": preset} if preset else {})},
        "time": {"days": spec.days, "time_step": "auto"},
        **{name: physics[name] for name in PHYSICS_SECTIONS},
        "thermodynamics": ThermodynamicsSettings(**spec.thermodynamics(preset)).model_dump(),
        "refreezing": RefreezingSettings(**spec.refreezing(preset)).model_dump(),
        "forcing": spec.forcing().model_dump(),
        "domain": domain.model_dump(),
        "output": {"path": f"{scenario}.nc", "interval_hours": spec.interval_hours},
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


MAX_OUTPUT_BYTES = 10e9
"""A run whose outputs would exceed this (bytes, before compression) needs --force."""
MAX_STEPS = 1e9
"""A run of more time steps than this needs --force (days of computing at any size)."""


def toml_string(value: str | Path) -> str:
    """``value`` as a TOML string (quotes, backslashes and control characters escaped)."""
    return tomlkit.string(str(value)).as_string()


def parse_override(text: str) -> tuple[list[str], object]:
    """``section.key=value`` to (path, value); the value is read as TOML, else as a string."""
    if "=" not in text:
        raise ConfigError([f"--set {text!r}: expected section.key=value"])
    if any(c in text for c in "\n\r"):
        raise ConfigError(
            [f"--set {text!r}: holds a line break; give one section.key=value per --set"]
        )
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


def _read_source(source: str | Path | dict) -> dict:
    """The configuration as a dict: a copy of ``source``, or the TOML file it names."""
    if isinstance(source, dict):
        return copy.deepcopy(source)
    path = Path(source)
    origin = str(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8-sig"))  # a byte-order mark is fine
    except FileNotFoundError:
        raise ConfigError([f"{origin}: no such file"]) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError([f"{origin}: not valid TOML: {exc}"]) from None
    except OSError as exc:
        raise ConfigError([f"{origin}: cannot be read: {exc.strerror or exc}"]) from None


def _apply_overrides(data: dict, overrides: Sequence[str]) -> dict:
    """``section.key=value`` overrides written into ``data`` (which is returned)."""
    for text in overrides:
        keys, value = parse_override(text)
        node = data
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise ConfigError([f"--set {text!r}: {k} is not a section"])
        node[keys[-1]] = value
    return data


def load_config(source: str | Path | dict, overrides: Sequence[str] = ()) -> Config:
    """Read, merge over the scenario's defaults, apply overrides and validate a configuration.

    ``source`` is a TOML file or an already-parsed dict; it must name ``run.scenario``.
    Raises :class:`ConfigError` listing every problem found.
    """
    data = _apply_overrides(_read_source(source), overrides)
    problems = [
        f"{name}: unknown section; allowed: {', '.join(SECTION_ORDER)}"
        for name in data
        if name not in SECTION_ORDER
    ]
    run = data.get("run", {})
    if not isinstance(run, dict):
        raise ConfigError([*problems, f"run: must be a section (a table), got {run!r}"])
    if not isinstance(run.get("scenario", ""), str):
        raise ConfigError([f"run.scenario = {run['scenario']!r}: allowed: {', '.join(SCENARIOS)}"])
    if "scenario" not in run:
        raise ConfigError([*problems, f"run.scenario: missing; allowed: {', '.join(SCENARIOS)}"])
    defaults = default_config(run["scenario"], run.get("preset"))
    merged = _merge(defaults, {k: v for k, v in data.items() if k in SECTION_ORDER})
    sections: dict[str, object] = {}
    models = section_models(run["scenario"])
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
    if not problems:
        problems.extend(SCENARIOS[run["scenario"]].check(sections["forcing"], parameters))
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
        source_file=None if isinstance(source, dict) else Path(source),
        thermodynamics=sections["thermodynamics"],
        refreezing=sections["refreezing"],
    )


def section_models(scenario: str) -> dict[str, type[BaseModel]]:
    """The settings class of each configuration section, for one scenario."""
    spec = SCENARIOS[scenario]
    return {
        "run": RunSettings,
        "time": TimeSettings,
        **PHYSICS_SECTIONS,
        "thermodynamics": ThermodynamicsSettings,
        "refreezing": RefreezingSettings,
        "forcing": spec.forcing,
        "domain": spec.domain,
        "output": OutputSettings,
    }


def to_toml(data: dict, scenario: str) -> str:
    """A commented TOML document: each key followed by its description and units."""
    models = section_models(scenario)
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
