"""What an ensemble is: its members, each an ordinary run's configuration, and its manifest.

An ensemble is a base configuration (a scenario or a TOML file, with ``--set`` overrides) and
a list of members, each the base with some keys changed:

- ``--vary KEY=VALUES``: the values of one configuration key, as a list
  (``drag.air_drag_coefficient=0.001,0.0015,0.002``) or a range ``start:stop:count`` (both
  ends included, evenly spaced); the members are the product of all the lists;
- ``--sample lhs:N``: instead of the product, N points of a Latin hypercube over the ranges
  ``start:stop`` (:class:`scipy.stats.qmc.LatinHypercube`, seeded by ``--seed``);
- ``--members N``: N members per point, differing in ``domain.seed`` (the seed of the initial
  ice's random jitter), drawn from ``--seed``.

Every member is validated before anything runs (:func:`define` raises one
:class:`~floedem.config.ConfigError` listing each bad member and key). The folder of an
ensemble holds a manifest (``ensemble.json``) with the ensemble's definition; a later command
into the same folder must define the same ensemble (:func:`check_manifest`), so that a rerun
resumes it and nothing else replaces its members' files.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import itertools
import json
import math
import os
import tomllib
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import tomlkit

from floedem.config import Config, ConfigError, load_config, section_models, toml_string
from floedem.scenarios import SCENARIOS

MANIFEST = "ensemble.json"
"""The manifest's file name in the ensemble's folder."""
MANIFEST_FORMAT = 1
MEMBER_OUTPUT = "member.nc"
"""Each member's particle output, in its own folder (grid and checkpoint beside it)."""
MEMBER_CONFIG = "config.toml"
"""Each member's resolved configuration, in its folder (``floedem run`` runs it as it is)."""
SEED_KEY = "domain.seed"
"""The key random members differ in: the seed of the initial ice's jitter."""
SEED_LIMIT = 2**31 - 1
"""Seeds are drawn from [0, SEED_LIMIT)."""
SIGNIFICANT_DIGITS = 12
"""Range values are rounded to this many significant digits (0.0015, not 0.0015000000000000002)."""
CLOSE_MATCHES = 3
"""How many similar keys an unknown key's message suggests."""
PER_RUN_OUTPUT_KEYS = ("path", "checkpoint_path", "overwrite")
"""output keys the ensemble sets per member; they are not part of its definition."""


@dataclass(frozen=True)
class Variation:
    """One ``--vary KEY=VALUES``: the key, its listed values, or its range."""

    key: str
    text: str
    values: tuple = ()
    """The values of a list or of a range with a count (the product runs over them)."""
    bounds: tuple[float, float] | None = None
    """(start, stop) of a range (a Latin hypercube samples within them)."""


@dataclass(frozen=True)
class Member:
    """One member: its name, the values it changes and its validated configuration."""

    name: str
    values: dict
    config: Config

    @property
    def folder(self) -> Path:
        """The member's folder (its output's)."""
        return Path(self.config.output.path).parent


@dataclass(frozen=True)
class Ensemble:
    """A validated ensemble: its folder, members, the keys they vary and its definition."""

    folder: Path
    members: tuple[Member, ...]
    parameters: tuple[str, ...]
    definition: dict
    """What the manifest records and a rerun must match (JSON-serialisable)."""
    command: str = ""
    clear_overlaps: bool = False
    """Each member pushes ice that starts overlapping clear (``floedem run --clear-overlaps``)
    instead of being refused; recorded in the definition, so a rerun must say the same."""

    def member(self, name: str) -> Member:
        """The member called ``name``."""
        for m in self.members:
            if m.name == name:
                return m
        raise KeyError(name)


# ------------------------------------------------------------------------------ parsing --


def _split_top_level(text: str) -> list[str]:
    """``text`` split at the commas that are outside brackets and quotes."""
    parts, depth, quote, start = [], 0, "", 0
    for k, char in enumerate(text):
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            parts.append(text[start:k])
            start = k + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _toml_value(raw: str) -> object:
    """A value as TOML reads it (numbers, booleans, quoted strings, lists), else the text."""
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def _number(raw: str) -> float | None:
    value = _toml_value(raw)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def _is_integer_text(raw: str) -> bool:
    return isinstance(_toml_value(raw), int) and not isinstance(_toml_value(raw), bool)


def _rounded(value: float) -> float:
    return float(f"{value:.{SIGNIFICANT_DIGITS}g}")


def parse_variation(text: str) -> Variation:
    """``KEY=VALUES`` to a :class:`Variation`; a ConfigError names what is wrong."""
    where = f"--vary {text!r}"
    if "=" not in text:
        raise ConfigError(
            [f"{where}: expected KEY=VALUES, e.g. drag.air_drag_coefficient=0.001,0.002"]
        )
    key, raw = (part.strip() for part in text.split("=", 1))
    path = key.split(".")
    if len(path) < 2 or not all(path):
        raise ConfigError([f"{where}: the key must be section.key, e.g. contact.restitution"])
    if not raw:
        raise ConfigError([f"{where}: no values after '='"])
    items = _split_top_level(raw)
    if len(items) == 1 and ":" in items[0]:
        pieces = [p.strip() for p in items[0].split(":")]
        numbers = [_number(p) for p in pieces]
        if all(n is not None for n in numbers):
            return _range(where, key, text, pieces, numbers)
    if any(not item for item in items):
        raise ConfigError([f"{where}: an empty value between commas"])
    return Variation(key, text, values=tuple(_toml_value(item) for item in items))


def _range(where: str, key: str, text: str, pieces: list[str], numbers: list) -> Variation:
    if len(pieces) not in (2, 3):
        raise ConfigError([f"{where}: a range is start:stop:count (or start:stop with --sample)"])
    start, stop = numbers[0], numbers[1]
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ConfigError([f"{where}: the range's ends must be finite numbers"])
    if len(pieces) == 2:
        return Variation(key, text, bounds=(start, stop))
    count = numbers[2]
    if not (_is_integer_text(pieces[2]) and count >= 1):
        raise ConfigError([f"{where}: the count {pieces[2]!r} must be a whole number >= 1"])
    if count == 1 and start != stop:
        raise ConfigError([f"{where}: a count of 1 needs start = stop (both ends are included)"])
    values = np.linspace(start, stop, int(count))
    if _is_integer_text(pieces[0]) and _is_integer_text(pieces[1]) and np.all(values % 1 == 0):
        chosen: tuple = tuple(int(v) for v in values)
    else:
        chosen = tuple(_rounded(float(v)) for v in values)
    return Variation(key, text, values=chosen, bounds=(start, stop))


def parse_sample(text: str | None) -> int | None:
    """``lhs:N`` to N (None: the product of the values)."""
    if text is None:
        return None
    kind, _, count = text.partition(":")
    if kind.strip().lower() != "lhs" or not count.strip().isdigit() or int(count) < 1:
        raise ConfigError(
            [f"--sample {text!r}: expected lhs:N, N >= 1 points of a Latin hypercube"]
        )
    return int(count)


# --------------------------------------------------------------------------- the members --


def known_keys(scenario: str) -> list[str]:
    """Every ``section.key`` of a scenario's configuration."""
    return [
        f"{section}.{key}"
        for section, model in section_models(scenario).items()
        for key in model.model_fields
    ]


def check_keys(scenario: str, keys: Sequence[str]) -> list[str]:
    """Problems with keys that are not in the scenario's configuration, with close matches."""
    allowed = known_keys(scenario)
    sections = {k.split(".")[0] for k in allowed}
    problems = []
    for key in keys:
        section, name = key.split(".")[:2]
        if f"{section}.{name}" in allowed:
            continue
        if section not in sections:
            what = f"unknown section {section!r}; sections: {', '.join(sorted(sections))}"
        else:
            what = f"unknown key of the {scenario} scenario's [{section}]"
        close = difflib.get_close_matches(key, allowed, n=CLOSE_MATCHES)
        hint = f"; did you mean {' or '.join(close)}?" if close else ""
        problems.append(f"--vary {key}: {what}{hint}")
    return problems


def _value_text(value: object) -> str:
    """A value as TOML, for a ``section.key=value`` override."""
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, tuple):
        value = list(value)
    return tomlkit.item(value).as_string()


def member_name(index: int, count: int) -> str:
    """``member-000``, ``member-001``, ... (wider for 1,000 members or more)."""
    return f"member-{index:0{max(3, len(str(count - 1)))}d}"


def _points(variations: Sequence[Variation], lhs: int | None, seed: int) -> list[dict]:
    """The parameter points: the product of the values, or a Latin hypercube."""
    if lhs is None:
        for v in variations:
            if not v.values:
                raise ConfigError(
                    [f"--vary {v.text!r}: a range needs a count, start:stop:count (or give "
                     "--sample lhs:N to sample start:stop)"]
                )  # fmt: skip
        keys = [v.key for v in variations]
        return [
            dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(v.values for v in variations))
        ]
    if not variations:
        raise ConfigError([f"--sample lhs:{lhs}: needs at least one --vary KEY=start:stop"])
    problems = [
        f"--vary {v.text!r}: with --sample lhs:N every --vary is a range start:stop"
        + (" (the count is N)" if v.bounds is not None else "")
        for v in variations
        if v.bounds is None or len(v.text.split("=", 1)[1].split(":")) != 2
    ]
    if problems:
        raise ConfigError(problems)
    from scipy.stats import qmc

    try:
        sampler = qmc.LatinHypercube(d=len(variations), rng=np.random.default_rng(seed))
    except TypeError:  # scipy before 1.15 names it seed
        sampler = qmc.LatinHypercube(d=len(variations), seed=np.random.default_rng(seed))
    unit = sampler.random(lhs)
    low = np.array([v.bounds[0] for v in variations])
    high = np.array([v.bounds[1] for v in variations])
    sample = low + unit * (high - low)
    return [{v.key: _rounded(float(row[j])) for j, v in enumerate(variations)} for row in sample]


def random_seeds(members: int, seed: int) -> list[int]:
    """``members`` distinct seeds of the initial ice, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return [int(s) for s in rng.choice(SEED_LIMIT, size=members, replace=False)]


def _target_source(target: str | Path | dict) -> str | Path | dict:
    if isinstance(target, dict):
        return target
    if str(target) in SCENARIOS:
        return {"run": {"scenario": str(target)}}
    path = Path(target)
    if path.suffix != ".toml" and not path.exists():
        raise ConfigError(
            [f"{target!r} is neither a scenario ({', '.join(SCENARIOS)}) nor a TOML file"]
        )
    return path


def _scenario_of(source: str | Path | dict, settings: Sequence[str], error: ConfigError) -> str:
    """The scenario a configuration names, even when it is not valid (else ``error``)."""
    from floedem.config import _apply_overrides, _read_source

    run = _apply_overrides(_read_source(source), [s for s in settings if s.startswith("run.")])
    scenario = run.get("run", {}).get("scenario") if isinstance(run.get("run"), dict) else None
    if scenario not in SCENARIOS:
        raise error
    return scenario


def definition_of(config: Config) -> dict:
    """A member's configuration as the manifest compares it: every key, less the files the
    ensemble chooses per member (JSON-ready)."""
    data = config.as_dict()
    data["output"] = {k: v for k, v in data["output"].items() if k not in PER_RUN_OUTPUT_KEYS}
    return json.loads(json.dumps(data))


def _member_overrides(folder: Path, name: str) -> list[str]:
    path = (folder / name / MEMBER_OUTPUT).resolve()
    return [
        f"output.path={toml_string(path)}",
        'output.checkpoint_path="none"',
        "output.overwrite=false",
    ]


CLEAR_HINT = (
    "(an ensemble: give floedem ensemble --clear-overlaps, or clear_overlaps=True in Python, or "
    "a smaller domain.jitter)"
)
"""How an ensemble's member refused for its initial overlaps is mended (after safety's hint)."""


def check_start(config: Config, clear_overlaps: bool = False) -> None:
    """Build ``config``'s model and check its start as ``floedem run`` does: the initial
    overlaps of the ice with the walls and with itself
    (:func:`floedem.safety.check_initial_overlaps`, the check a run makes before its first
    step), or, with ``clear_overlaps``, that :func:`floedem.safety.clear_initial_overlaps`
    can push the ice clear (what the run then does). Raises :class:`ConfigError` for the
    configuration and :class:`~floedem.errors.InputError` for the start."""
    from floedem.safety import check_initial_overlaps, clear_initial_overlaps

    case = config.build()
    if clear_overlaps:
        clear_initial_overlaps(case.model)
    else:
        check_initial_overlaps(case.model)


def _validate(
    source: str | Path | dict,
    base: Sequence[str],
    planned: list[tuple[str, dict]],
    folder: Path,
    clear_overlaps: bool = False,
) -> list[Member]:
    """Each planned member's configuration, loaded and built, and its start checked
    (:func:`check_start`); every problem of every member in one ConfigError (a problem all
    members share is named once)."""
    from floedem.errors import InputError

    members, problems = [], {}
    for name, values in planned:
        overrides = [*base, *(f"{k}={_value_text(v)}" for k, v in values.items())]
        try:
            config = load_config(source, [*overrides, *_member_overrides(folder, name)])
            check_start(config, clear_overlaps)
        except ConfigError as exc:
            problems[name] = (values, exc.problems)
            continue
        except InputError as exc:
            hint = "" if clear_overlaps else f" {CLEAR_HINT}"
            problems[name] = (values, [f"{exc}{hint}"])
            continue
        members.append(Member(name, values, config))
    if not problems:
        return members
    lines = {tuple(p) for _, p in problems.values()}
    if len(problems) == len(planned) and len(lines) == 1:
        raise ConfigError([f"every member: {line}" for line in next(iter(lines))])
    out = []
    for name, (values, lines_) in problems.items():
        shown = ", ".join(f"{k}={v!r}" for k, v in values.items())
        out += [f"{name} ({shown}): {line}" if shown else f"{name}: {line}" for line in lines_]
    raise ConfigError(out)


def _parsed_variations(vary: Sequence[str]) -> tuple[list, list[str]]:
    """The ``--vary`` texts parsed, and the problems: unreadable texts, a key given twice."""
    problems: list[str] = []
    variations = []
    for text in vary:
        try:
            variations.append(parse_variation(text))
        except ConfigError as exc:
            problems += exc.problems
    keys = [v.key for v in variations]
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    problems += [
        f"--vary {k}: given more than once; list all its values in one --vary" for k in repeated
    ]
    return variations, problems


def _random_member_problems(
    members: int, keys: list[str], base: Config | None, scenario: str
) -> list[str]:
    """What keeps ``--members`` from giving members that differ (in ``domain.seed``)."""
    if members <= 1:
        return []
    if SEED_KEY in keys:
        return [f"--members {members} draws {SEED_KEY} itself; do not --vary it too"]
    if "seed" not in section_models(scenario)["domain"].model_fields:
        return [f"--members {members}: the {scenario} scenario has no {SEED_KEY}"]
    if (
        base is not None
        and getattr(base.domain, "jitter", 1.0) == 0.0
        and ("domain.jitter" not in keys)
    ):
        return [
            f"--members {members}: the members would differ only in {SEED_KEY}, which moves "
            "the initial ice only when domain.jitter > 0, and it is 0; give e.g. "
            "--set domain.jitter=20 (m), or --members 1"
        ]
    return []


def define(
    target: str | Path | dict,
    folder: str | Path,
    vary: Sequence[str] = (),
    members: int = 1,
    seed: int = 0,
    sample: str | None = None,
    settings: Sequence[str] = (),
    command: str = "",
    clear_overlaps: bool = False,
) -> Ensemble:
    """The ensemble of ``floedem ensemble TARGET --vary ... --out FOLDER``, every member
    validated, its start included (a :class:`ConfigError` lists all problems of all members
    at once).

    ``target``: a scenario name, a TOML file or a configuration dict; ``settings``:
    ``section.key=value`` overrides of the base (``--set``); ``vary``: ``KEY=VALUES`` texts;
    ``members``: members per point, differing in ``domain.seed``; ``sample``: ``"lhs:N"``;
    ``clear_overlaps``: each member pushes ice that starts overlapping clear instead of being
    refused (``--clear-overlaps``).
    """
    folder = Path(folder)
    source = _target_source(target)
    if members < 1:
        raise ConfigError([f"--members {members}: must be >= 1"])
    variations, problems = _parsed_variations(vary)
    keys = [v.key for v in variations]
    try:
        base: Config | None = load_config(source, list(settings))
        scenario = base.run.scenario
    except ConfigError as exc:  # the members may mend it (a varied key); they are checked below
        base, scenario = None, _scenario_of(source, settings, exc)
    problems += check_keys(scenario, keys)
    problems += _random_member_problems(members, keys, base, scenario)
    try:
        lhs = parse_sample(sample)
    except ConfigError as exc:
        problems += exc.problems
        lhs = None
    if problems:
        raise ConfigError(problems)
    points = _points(variations, lhs, seed)
    seeds = random_seeds(members, seed) if members > 1 else [None]
    planned_values = [
        {**point, **({SEED_KEY: s} if s is not None else {})} for point in points for s in seeds
    ]
    planned = [(member_name(k, len(planned_values)), v) for k, v in enumerate(planned_values)]
    validated = _validate(source, settings, planned, folder, clear_overlaps)
    parameters = (*keys, *((SEED_KEY,) if members > 1 else ()))
    how = {
        "vary": [v.text for v in variations],
        "sample": sample,
        "members_per_point": members,
        "seed": seed,
        "settings": list(settings),
        **_clearing(clear_overlaps),
    }
    definition = {
        "base": definition_of(validated[0].config),
        "parameters": list(parameters),
        "how": how,
        "members": [{"name": m.name, "values": m.values} for m in validated],
    }
    return Ensemble(
        folder,
        tuple(validated),
        parameters,
        json.loads(json.dumps(definition)),
        command,
        clear_overlaps,
    )


def _clearing(clear_overlaps: bool) -> dict:
    """What the definition records of --clear-overlaps: only that it was given (so that the
    manifests of ensembles without it stay as they were)."""
    return {"clear_overlaps": True} if clear_overlaps else {}


def from_configs(
    configs: Sequence[Config | dict | str | Path],
    folder: str | Path,
    clear_overlaps: bool = False,
) -> Ensemble:
    """An ensemble of the given configurations (the Python API's members): each runs in
    ``FOLDER/member-XXX/`` whatever its own output path; the keys whose values differ between
    them are the ensemble's parameters. Each is validated, its start included
    (:func:`check_start`; ``clear_overlaps`` as in :func:`define`)."""
    from floedem.errors import InputError

    folder = Path(folder)
    if not configs:
        raise ConfigError(["an ensemble needs at least one configuration"])
    dicts = []
    for c in configs:
        if isinstance(c, Config):
            dicts.append(c.as_dict())
        elif isinstance(c, dict):
            dicts.append(c)
        else:
            dicts.append(tomllib.loads(Path(c).read_text(encoding="utf-8-sig")))
    names = [member_name(k, len(dicts)) for k in range(len(dicts))]
    members, problems = [], []
    for name, data in zip(names, dicts, strict=True):
        try:
            config = load_config(data, _member_overrides(folder, name))
            check_start(config, clear_overlaps)
            members.append(Member(name, {}, config))
        except ConfigError as exc:
            problems += [f"{name}: {line}" for line in exc.problems]
        except InputError as exc:
            problems.append(f"{name}: {exc}" + ("" if clear_overlaps else f" {CLEAR_HINT}"))
    if problems:
        raise ConfigError(problems)
    flat = [_flatten(definition_of(m.config)) for m in members]
    keys = [k for k in flat[0] if any(f.get(k) != flat[0][k] for f in flat)]
    keys += sorted({k for f in flat for k in f if k not in flat[0]})
    members = [
        dataclasses.replace(m, values={k: f.get(k) for k in keys})
        for m, f in zip(members, flat, strict=True)
    ]
    definition = {
        "base": definition_of(members[0].config),
        "parameters": keys,
        "how": {"configurations": len(members), **_clearing(clear_overlaps)},
        "members": [
            {"name": m.name, "values": m.values, "config": definition_of(m.config)} for m in members
        ],
    }
    return Ensemble(
        folder,
        tuple(members),
        tuple(keys),
        json.loads(json.dumps(definition)),
        clear_overlaps=clear_overlaps,
    )


def _flatten(data: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, dotted + "."))
        else:
            out[dotted] = json.dumps(value) if isinstance(value, list) else value
    return out


# ----------------------------------------------------------------------------- manifest --


def definition_hash(definition: dict) -> str:
    """A short hash of a definition (canonical JSON)."""
    text = json.dumps(definition, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def read_manifest(folder: str | Path) -> dict | None:
    """The manifest of the ensemble in ``folder``, or None if there is none."""
    path = Path(folder) / MANIFEST
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError([f"{path}: not a readable ensemble manifest ({exc})"]) from None
    if data.get("kind") != "floedem ensemble" or "definition" not in data:
        raise ConfigError([f"{path}: not a floedem ensemble manifest"])
    return data


_HOW_NAMES = {
    "vary": "--vary",
    "sample": "--sample",
    "members_per_point": "--members",
    "seed": "--seed",
    "settings": "--set",
    "clear_overlaps": "--clear-overlaps",
}
"""How the differences name the entries of a definition's ``how`` (its command's options)."""


def differences(old: dict, new: dict, limit: int = 6) -> list[str]:
    """What differs between two definitions, in words (at most ``limit`` lines)."""
    lines = []
    if old["parameters"] != new["parameters"]:
        lines.append(f"varied keys {old['parameters']} -> {new['parameters']}")
    if len(old["members"]) != len(new["members"]):
        lines.append(f"{len(old['members'])} members -> {len(new['members'])}")
    for a, b in zip(old["members"], new["members"], strict=False):
        if a != b:
            lines.append(f"{a['name']}: {a['values']} -> {b['values']}")
    how_old = {"clear_overlaps": False, **_flatten(old.get("how", {}))}
    how_new = {"clear_overlaps": False, **_flatten(new.get("how", {}))}
    for key in sorted(set(how_old) | set(how_new)):
        if how_old.get(key) != how_new.get(key):
            lines.append(
                f"{_HOW_NAMES.get(key, key)}: {how_old.get(key)!r} -> {how_new.get(key)!r}"
            )
    flat_old, flat_new = _flatten(old["base"]), _flatten(new["base"])
    for key in sorted(set(flat_old) | set(flat_new)):
        if flat_old.get(key) != flat_new.get(key):
            lines.append(f"{key}: {flat_old.get(key)!r} -> {flat_new.get(key)!r}")
    if len(lines) > limit:
        lines = [*lines[:limit], f"... and {len(lines) - limit} more"]
    return lines


def check_folder(ensemble: Ensemble) -> dict | None:
    """The folder's manifest if it defines this ensemble (a rerun), None if the folder is new or
    empty; another ensemble's folder, or a folder of other files, is refused. Writes nothing."""
    folder = ensemble.folder
    existing = read_manifest(folder)
    if existing is not None:
        if existing["definition"] != ensemble.definition:
            lines = differences(existing["definition"], ensemble.definition)
            raise ConfigError(
                [
                    f"{folder}: holds another ensemble (its {MANIFEST} defines it); this command "
                    "defines a different one, and its members' files are left as they are. "
                    "Write it to a new folder with --out, or rerun the command that made it. "
                    "Differences (recorded -> now):",
                    *(f"  {line}" for line in lines),
                ]
            )
        return existing
    if folder.exists() and not folder.is_dir():
        raise ConfigError([f"--out {folder}: is a file, not a folder"])
    if folder.exists() and any(folder.iterdir()):
        raise ConfigError(
            [f"--out {folder}: the folder holds other files and no {MANIFEST}; an ensemble "
             "is written to a new or empty folder"]
        )  # fmt: skip
    return None


def check_manifest(ensemble: Ensemble) -> dict:
    """The folder's manifest if it defines this ensemble; a new one, written, if the folder is
    new or empty. Another ensemble's folder, or a folder of other files, is refused (nothing in
    it is touched): :func:`check_folder`."""
    existing = check_folder(ensemble)
    if existing is not None:
        return existing
    folder = ensemble.folder
    import floedem

    manifest = {
        "kind": "floedem ensemble",
        "format_version": MANIFEST_FORMAT,
        "ensemble_id": uuid.uuid4().hex,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "floedem_version": floedem.__version__,
        "command": ensemble.command,
        "definition_hash": definition_hash(ensemble.definition),
        "definition": ensemble.definition,
    }
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1))
    os.replace(tmp, folder / MANIFEST)
    return manifest


def write_member_configs(ensemble: Ensemble) -> None:
    """Each member's resolved configuration as ``member-XXX/config.toml``, written once; one
    that says something else now (edited by hand) is refused, not replaced."""
    changed = []
    for m in ensemble.members:
        path = m.folder / MEMBER_CONFIG
        text = m.config.to_toml()
        if path.exists():
            try:
                same = tomllib.loads(path.read_text()) == tomllib.loads(text)
            except (OSError, tomllib.TOMLDecodeError):
                same = False
            if not same:
                changed.append(str(path))
    if changed:
        raise ConfigError(
            [f"{p}: differs from the member the ensemble defines (edited?); it is left as it "
             "is and nothing was run. Put it back, or run the change as a new ensemble"
             for p in changed]
        )  # fmt: skip
    for m in ensemble.members:
        path = m.folder / MEMBER_CONFIG
        if path.exists():
            continue
        m.folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(m.config.to_toml())
        os.replace(tmp, path)
