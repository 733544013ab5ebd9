"""What a study is: variants x scenario families x episodes, read from YAML and validated.

A **variant** is a policy with overrides: mechanisms switched off (``without``: the ablations of
:data:`dogwalk_policies.dog_walking.MECHANISMS`, plus ``formation_constraint``, which lets an episode run
on after a broken leash), :class:`~dogwalk_policies.config.DogWalkingConfig` fields (``config``) and env
settings (``env``: :class:`~dogwalk_env.EnvConfig` fields, ``sensor_noise``, ``noise_scale`` which scales
every noise level, ``current`` [m/s, world x y z] applied to every tank). ``env.preset`` picks the
EnvConfig preset; without it a variant runs in :func:`dogwalk.registry.run_preset` ``(policy)`` (a learned
policy in its training preset, any other in ``EnvConfig().preset``), and its records say which. A study
file::

    name: my_study
    episodes: 100                     # per variant and family
    seed: 10000                       # held-out random tanks (S, i); tuning uses seeds 0-499
    families: [random:1, case2, random:1+current]   # --scenario values
    variants:                         # explicit variants
      - {name: dog_walking, policy: dog_walking}
      - {name: no weighting, policy: dog_walking, without: [weighting]}
    sweeps:                           # one parameter over values, once per listed policy
      - {parameter: config.t_o, values: [1, 2, 4, 8], policies: [dog_walking]}   # the baseline has no t_o
    grid:                             # or the full product of several parameters
      policy: [dog_walking, ibvs]
      env.sensor_noise: [false, true]

Every unknown key, field, mechanism or policy is refused with a :class:`StudyError` naming it and what
is allowed; so are a value of the wrong type (a name where a list is expected, a list where a mapping is),
a repeated key and a study that expands to no variant.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Final


from dogwalk import registry
from dogwalk.errors import EvaluationError
from dogwalk.families import resolve_scenario
from dogwalk_baselines.ibvs import BASELINE_OFF
from dogwalk_env.config import EnvConfig
from dogwalk_env.scenarios.fields import ScenarioError, describe_value, key_text, short_repr
from dogwalk_env.scenarios.files import MAX_FILE_BYTES, parse_yaml
from dogwalk_env.scenarios.limits import MAX_CURRENT
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import MECHANISMS, PAPER_CONFIG, dog_walking_spec
from dogwalk_policies.spec import PolicySpec


class StudyError(EvaluationError):
    """A bad study file or value; the one-line message names the field and what is allowed."""


#: Switches beyond the controller's mechanisms: the formation constraint of eq. (8) is the env's
#: episode end on a broken leash.
ENV_SWITCHES: Final[tuple[str, ...]] = ("formation_constraint",)
SWITCHES: Final[tuple[str, ...]] = (*MECHANISMS, *ENV_SWITCHES)
#: Policies whose config and mechanisms a variant may change (the others run as they are).
CONFIGURABLE: Final[tuple[str, ...]] = ("dog_walking", "dog_walking_paper", "ibvs")
#: The config a configurable policy starts from, before a variant's overrides (the registered
#: dog_walking_paper's, the paper's lambda rule: docs/controllers.md Round 17); DogWalkingConfig() otherwise.
BASE_CONFIG: Final[dict[str, DogWalkingConfig]] = {"dog_walking_paper": PAPER_CONFIG}
#: Env settings a variant may set besides the EnvConfig fields.
ENV_EXTRA: Final[tuple[str, ...]] = ("sensor_noise", "noise_scale", "current")
#: EnvConfig fields that are noise levels (scaled by ``noise_scale``).
NOISE_FIELDS: Final[tuple[str, ...]] = tuple(f.name for f in dataclasses.fields(EnvConfig)
                                             if f.name.endswith("_noise") or f.name == "tag_dropout")
_TOP_KEYS: Final[tuple[str, ...]] = ("name", "description", "episodes", "seed", "families", "variants", "sweeps",
                                     "grid")
# "without", not "off": YAML 1.1 reads a bare off as false.
_VARIANT_KEYS: Final[tuple[str, ...]] = ("name", "policy", "without", "config", "env")
_SWEEP_KEYS: Final[tuple[str, ...]] = ("parameter", "values", "policies", "without", "env")
_SWITCH_WORDS: Final[tuple[str, str]] = ("switches", "switch(es)")
#: Most variants x families x episodes one study may hold.
MAX_EPISODES: Final[int] = 2_000_000


@dataclasses.dataclass(frozen=True)
class Variant:
    """One policy with its overrides (see the module docstring); ``label`` names it in tables."""

    label: str
    policy: str = "dog_walking"
    off: tuple[str, ...] = ()
    config: tuple[tuple[str, Any], ...] = ()
    env: tuple[tuple[str, Any], ...] = ()
    #: For sweeps: the swept parameter and this variant's value (figures plot against it).
    swept: tuple[str, Any] | None = None

    def overrides(self) -> dict[str, Any]:
        """The variant as JSON (what each episode record carries), with the preset it runs in."""
        return {"policy": self.policy, "without": list(self.off), "config": dict(self.config),
                "env": {**dict(self.env), "preset": self.preset}}

    @property
    def preset(self) -> str:
        """The EnvConfig preset the variant runs in (``env.preset``, else the policy's default)."""
        return str(dict(self.env).get("preset") or registry.run_preset(self.policy)[0])

    def preset_warning(self) -> str | None:
        """A one-line warning when a learned policy is asked to run outside its training preset."""
        return registry.run_preset(self.policy, dict(self.env).get("preset"))[1]

    def policy_spec(self) -> PolicySpec:
        """The policy, built fresh (configurable policies get the config and mechanism overrides)."""
        mech = tuple(o for o in self.off if o in MECHANISMS)
        if self.policy not in CONFIGURABLE:
            return registry.load_policy(self.policy)  # a damaged model file: one line naming it
        cfg = BASE_CONFIG.get(self.policy, DogWalkingConfig()).replace(**dict(self.config))
        off = tuple(sorted(set(mech) | (set(BASELINE_OFF) if self.policy == "ibvs" else set())))
        return dog_walking_spec(cfg, off, name=self.label)

    def env_kwargs(self) -> dict[str, Any]:
        """``BatchedDogWalkEnv`` keyword arguments (EnvConfig overrides, noise, the formation switch)."""
        env = dict(self.env)
        kwargs: dict[str, Any] = {k: (tuple(v) if isinstance(v, list) else v) for k, v in env.items()
                                  if k not in ENV_EXTRA}
        scale = float(env.get("noise_scale", 1.0))
        if scale != 1.0:
            base = EnvConfig()
            for name in NOISE_FIELDS:
                value = kwargs.get(name, getattr(base, name)) * scale
                kwargs[name] = min(value, 1.0) if name == "tag_dropout" else value  # a probability
        if "formation_constraint" in self.off:
            kwargs["terminate_on_formation_break"] = False
        kwargs["preset"] = self.preset
        return kwargs

    @property
    def sensor_noise(self) -> bool:
        return bool(dict(self.env).get("sensor_noise", False))

    @property
    def current(self) -> tuple[float, float, float] | None:
        value = dict(self.env).get("current")
        return None if value is None else (float(value[0]), float(value[1]), float(value[2]))


@dataclasses.dataclass(frozen=True)
class Study:
    """A validated study: every variant on every family for ``episodes`` episodes with base seed ``seed``."""

    name: str
    families: tuple[str, ...]
    episodes: int
    seed: int
    variants: tuple[Variant, ...]
    description: str = ""

    @property
    def total_episodes(self) -> int:
        return len(self.variants) * len(self.families) * self.episodes

    def with_episodes(self, episodes: int | None, seed: int | None = None) -> Study:
        """The study with ``--episodes`` / ``--seed`` overrides applied (validated)."""
        data = dataclasses.replace(self, episodes=self.episodes if episodes is None else episodes,
                                   seed=self.seed if seed is None else seed)
        _check_count("episodes", data.episodes, 1)
        _check_count("seed", data.seed, 0)
        _check_total(data)
        return data


# ------------------------------------------------------------------------------------------- parsing
def builtin_names() -> list[str]:
    """The studies that ship with the package (``dogwalk study NAME``)."""
    return sorted(p.name[:-5] for p in resources.files(__package__).joinpath("specs").iterdir()
                  if p.name.endswith(".yaml"))


def load_study(value: str) -> Study:
    """A built-in study name or a YAML file, validated.

    Raises:
        StudyError: unknown name, unreadable file, or any invalid entry (the message names it).
    """
    if value in builtin_names():
        text = resources.files(__package__).joinpath("specs", f"{value}.yaml").read_text(encoding="utf-8")
        where = value
    else:
        path = Path(value)
        if not path.is_file():
            raise StudyError(f"unknown study {value!r}: not a built-in ({', '.join(builtin_names())}) nor a file")
        try:
            with path.open("rb") as file:
                raw = file.read(MAX_FILE_BYTES + 1)
            text = raw.decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise StudyError(f"{value}: cannot read the study file ({exc})") from None
        if len(raw) > MAX_FILE_BYTES:
            raise StudyError(f"{value}: larger than {MAX_FILE_BYTES >> 20} MiB; a study file is a few kilobytes "
                             "of YAML")
        where = str(path)
    return parse_study(_read_yaml(text, where), where)


def _read_yaml(text: str, where: str) -> Any:
    """The YAML document in ``text``, read as strictly as a scenario file (:func:`parse_yaml`), or a
    one-line StudyError naming ``where``."""
    try:
        return parse_yaml(text, "a study needs 5 levels: variants, a variant, its env, current")
    except ScenarioError as exc:
        raise StudyError(f"{where}: {' '.join((exc.detail or exc.field).split())}") from None


def parse_study(data: Any, where: str = "study") -> Study:
    """Validate a study document (the parsed YAML)."""
    if not isinstance(data, Mapping):
        raise StudyError(f"{where}: a study is a mapping with keys {list(_TOP_KEYS)}, got {type(data).__name__}")
    _check_keys(data, _TOP_KEYS, where)
    name = _text(data, "name", where) or Path(where).stem
    description = " ".join((_text(data, "description", where) or "").split())
    episodes = _check_count(f"{where}: episodes", data.get("episodes", 100), 1)
    seed = _check_count(f"{where}: seed", data.get("seed", 0), 0)
    families = data.get("families")
    if not isinstance(families, list) or not families or not all(isinstance(f, str) for f in families):
        raise StudyError(f"{where}: families must be a non-empty list of scenario values "
                         "(built-in names, random, random:K, random:MIN-MAX or YAML files)")
    for k, fam in enumerate(families):
        try:
            resolve_scenario(fam)
        except Exception as exc:  # noqa: BLE001 -- any bad scenario value gets the study's one-line form
            text = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)  # not "[Errno 2] ..."
            raise StudyError(f"{where}: families[{k}] {fam!r}: {' '.join(text.split())}") from None
    variants: list[Variant] = []
    for k, entry in enumerate(_as_list(data.get("variants"), f"{where}: variants")):
        variants.append(_variant(entry, f"{where}: variants[{k}]"))
    for k, entry in enumerate(_as_list(data.get("sweeps"), f"{where}: sweeps")):
        variants += _sweep(entry, f"{where}: sweeps[{k}]")
    if data.get("grid") is not None:
        variants += _grid(data["grid"], f"{where}: grid")
    if not variants:
        raise StudyError(f"{where}: the study has no variant: give variants, sweeps or a grid")
    labels = [v.label for v in variants]
    dupes = sorted({x for x in labels if labels.count(x) > 1})
    if dupes:
        raise StudyError(f"{where}: variant names must be unique, repeated: {dupes}")
    study = Study(name=name, families=tuple(families), episodes=episodes, seed=seed, variants=tuple(variants),
                  description=description)
    _check_total(study)
    return study


def _as_list(value: Any, where: str) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise StudyError(f"{where} must be a list, got {type(value).__name__}")
    return value


def _text(data: Mapping[str, Any], key: str, where: str) -> str | None:
    """``data[key]`` if it is a string, None if absent or null; anything else is refused, not stringified."""
    value = data.get(key)
    if value is not None and not isinstance(value, str):
        raise StudyError(f"{where}: {key} must be a string, got {describe_value(value)}")
    return value


def _mapping(value: Any, where: str) -> dict[Any, Any]:
    """A ``field: value`` mapping (``config``, ``env``); absent or null is empty."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise StudyError(f"{where} must be a mapping of field: value, got {describe_value(value)}")
    return dict(value)


def _names(value: Any, allowed: Sequence[str], where: str, what: tuple[str, str]) -> list[str]:
    """A list of names from ``allowed``; ``what`` is (plural, "unknown ..." form) of what they name. A lone
    name is refused with a hint rather than read letter by letter; absent or null is empty."""
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
        hint = f" (write [{value}])" if isinstance(value, str) and value in allowed else ""
        raise StudyError(f"{where} must be a list of {what[0]} from {list(allowed)}, got {describe_value(value)}{hint}")
    bad = sorted(set(value) - set(allowed))
    if bad:
        raise StudyError(f"{where}: unknown {what[1]} {bad}; allowed: {list(allowed)}")
    return value


def _real(value: Any) -> bool:
    """A finite int or float, not a bool (a 400-digit integer is not: it overflows a float)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _check_keys(data: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    unknown = sorted(key_text(k) for k in data if k not in allowed)
    if unknown:
        raise StudyError(f"{where}: unknown field(s) {unknown}; allowed: {list(allowed)}")


def _check_count(where: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise StudyError(f"{where} must be an integer >= {least}, got {value!r}")
    return value


def _check_total(study: Study) -> None:
    if study.total_episodes > MAX_EPISODES:
        raise StudyError(f"{study.name}: {study.total_episodes} episodes (variants x families x episodes) is more "
                         f"than {MAX_EPISODES}; lower episodes or split the study")


def _variant(entry: Any, where: str, label: str | None = None, swept: tuple[str, Any] | None = None) -> Variant:
    if not isinstance(entry, Mapping):
        raise StudyError(f"{where}: a variant is a mapping with keys {list(_VARIANT_KEYS)}, "
                         f"got {describe_value(entry)}")
    _check_keys(entry, _VARIANT_KEYS, where)
    policy = entry.get("policy", "dog_walking")
    if not isinstance(policy, str):
        raise StudyError(f"{where}: policy must be a policy name from {registry.policy_names()}, "
                         f"got {describe_value(policy)}")
    if policy not in registry.policy_names() and not _trained_run(policy):
        raise StudyError(f"{where}: policy {short_repr(policy)} unknown; known: {registry.policy_names()}, or the "
                         "path of a trained model.zip or team run folder that exists")
    off = _names(entry.get("without"), SWITCHES, f"{where}: without", _SWITCH_WORDS)
    config = _mapping(entry.get("config"), f"{where}: config")
    env = _mapping(entry.get("env"), f"{where}: env")
    if (config or set(off) & set(MECHANISMS)) and policy not in CONFIGURABLE:
        raise StudyError(f"{where}: policy {policy!r} takes no config or mechanism switches (only {list(CONFIGURABLE)})")
    _check_config(config, f"{where}: config")
    _check_env(env, f"{where}: env")
    name = label or _text(entry, "name", where) or _auto_label(policy, off, config, env)
    return Variant(label=name, policy=policy, off=tuple(sorted(set(off))), config=tuple(sorted(config.items())),
                   env=tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in env.items())), swept=swept)


def _trained_run(policy: str) -> bool:
    """Whether ``policy`` is a trained model file or a team run (folder, or folder:robot[:partner]) that
    exists here, as ``dogwalk evaluate --policy`` takes them."""
    from dogwalk_policies.learned_team import is_team_run

    return (registry.is_model_path(policy) and Path(policy).is_file()) or is_team_run(policy)


def variant_from_overrides(overrides: Mapping[str, Any], label: str, where: str) -> Variant:
    """A variant back from :meth:`Variant.overrides` (what a record's ``replay`` carries), validated;
    ``where`` names it in errors (the record and its field)."""
    if not isinstance(overrides, Mapping):
        raise StudyError(f"{where}: variant overrides must be a mapping, got {describe_value(overrides)}")
    return _variant({"name": label, **overrides}, where)


def _check_config(config: Mapping[str, Any], where: str) -> None:
    known = DogWalkingConfig.field_names()
    unknown = sorted(key_text(k) for k in config if k not in known)
    if unknown:
        raise StudyError(f"{where}: unknown DogWalkingConfig field(s) {unknown}; allowed: {list(known)}")
    _check_plain(config, where)
    try:
        DogWalkingConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in config.items()})
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: a 400-digit integer
        raise StudyError(f"{where}: {' '.join(str(exc).split())}") from None


def _check_env(env: Mapping[str, Any], where: str) -> None:
    known = [f.name for f in dataclasses.fields(EnvConfig)]
    unknown = sorted(key_text(k) for k in env if k not in known and k not in ENV_EXTRA)
    if unknown:
        raise StudyError(f"{where}: unknown env setting(s) {unknown}; allowed: EnvConfig fields {known} and "
                         f"{list(ENV_EXTRA)}")
    _check_plain(env, where)
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in env.items() if k not in ENV_EXTRA}
    try:
        EnvConfig(**fields)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: a 400-digit integer
        raise StudyError(f"{where}: {' '.join(str(exc).split())}") from None
    if "sensor_noise" in env and not isinstance(env["sensor_noise"], bool):
        raise StudyError(f"{where}: sensor_noise must be true or false, got {describe_value(env['sensor_noise'])}")
    if "noise_scale" in env:
        s = env["noise_scale"]
        if not _real(s) or not 0 <= s <= 20:
            raise StudyError(f"{where}: noise_scale must be a number in [0, 20], got {describe_value(s)}")
    if "current" in env:
        c = env["current"]
        if not isinstance(c, list) or len(c) != 3 or not all(_real(x) for x in c) or math.hypot(*c) > MAX_CURRENT:
            raise StudyError(f"{where}: current must be [x, y, z] in m/s with a speed <= {MAX_CURRENT}, "
                             f"got {describe_value(c)}")


def _check_plain(settings: Mapping[str, Any], where: str) -> None:
    """Every setting is a number, a switch, a short name or a short flat list of them (a pair, [x, y, z]).

    Checked before the configs see the values, whose messages print them in full: a nested list, an alias
    bomb or a megabyte string would make that one line unreadable (or take minutes to write)."""
    def plain(x: Any) -> bool:
        return x is None or isinstance(x, (bool, int, float)) or (isinstance(x, str) and len(x) <= 100)

    for k, v in settings.items():
        if not (plain(v) or (isinstance(v, list) and len(v) <= 8 and all(plain(x) for x in v))):
            raise StudyError(f"{where}: {k} must be a number, true/false, a name or a short list of numbers, "
                             f"got {describe_value(v)}")
        if any(isinstance(x, int) and x.bit_length() > 1000 for x in (v if isinstance(v, list) else [v])):
            raise StudyError(f"{where}: {k} is out of range (no setting is near 1e300), got {describe_value(v)}")


def _auto_label(policy: str, off: Sequence[str], config: Mapping[str, Any], env: Mapping[str, Any]) -> str:
    parts = [policy] + [f"no {o}" for o in sorted(off)] + [f"{k}={_fmt(v)}" for k, v in sorted(config.items())]
    parts += [f"{k}={_fmt(v)}" for k, v in sorted(env.items())]
    return " ".join(parts)


def _fmt(value: Any, depth: int = 0) -> str:
    """A value as a label shows it (``2``, ``[0.3,0.5]``); labels are made before the value is validated, so
    anything deeper or longer than a real setting (an alias bomb) is shown shortened, not walked."""
    if isinstance(value, (list, tuple)):
        if depth >= 2 or len(value) > 8:
            return short_repr(value)
        return "[" + ",".join(_fmt(v, depth + 1) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return value if isinstance(value, str) and len(value) <= 40 else short_repr(value)


def _assign(entry: dict[str, Any], parameter: str, value: Any, where: str) -> None:
    """Put ``parameter = value`` (``policy``, ``without``, ``config.X`` or ``env.X``) into a variant entry."""
    if parameter in ("policy", "without"):
        entry[parameter] = value
        return
    head, _, field = parameter.partition(".")
    if head not in ("config", "env") or not field:
        raise StudyError(f"{where}: parameter {parameter!r} must be policy, without, config.FIELD or env.FIELD")
    entry.setdefault(head, {})[field] = value


def _sweep(entry: Any, where: str) -> list[Variant]:
    if not isinstance(entry, Mapping):
        raise StudyError(f"{where}: a sweep is a mapping with keys {list(_SWEEP_KEYS)}, got {describe_value(entry)}")
    _check_keys(entry, _SWEEP_KEYS, where)
    parameter, values = entry.get("parameter"), entry.get("values")
    if not isinstance(parameter, str):
        raise StudyError(f"{where}: parameter must be a string such as config.t_o or env.noise_scale, "
                         f"got {describe_value(parameter)}")
    if not isinstance(values, list) or not values:
        raise StudyError(f"{where}: values must be a non-empty list, got {describe_value(values)}")
    # Checked here, before they are copied into each variant: a lone name would be read letter by letter.
    if entry.get("policies") == []:
        raise StudyError(f"{where}: policies must be a non-empty list of policies from {registry.policy_names()} "
                         "(leave it out for [dog_walking])")
    policies = _names(entry.get("policies"), registry.policy_names(), f"{where}: policies",
                      ("policies", "policy(ies)")) or ["dog_walking"]
    without = _names(entry.get("without"), SWITCHES, f"{where}: without", _SWITCH_WORDS)
    env = _mapping(entry.get("env"), f"{where}: env")
    # Only the values' shapes here: a setting may need the swept value (camera_rate_hz with a swept dt), so
    # each variant checks its whole env once the value is in (_variant).
    _check_plain(env, f"{where}: env")
    # A sweep with its own preset or sensor noise says so in its labels, so one study can sweep a parameter
    # in both presets, or with and without noise.
    preset = env.get("preset")
    tags = ([str(preset)] if preset is not None else []) + (["noise"] if env.get("sensor_noise") is True else [])
    tail = f" ({', '.join(tags)})" if tags else ""
    out = []
    for policy in policies:
        for value in values:
            v: dict[str, Any] = {"policy": policy, "without": list(without), "env": dict(env)}
            _assign(v, parameter, value, where)
            out.append(_variant(v, f"{where} ({parameter}={_fmt(value)})",
                                label=f"{policy} {parameter.split('.')[-1]}={_fmt(value)}{tail}",
                                swept=(parameter, value)))
    return out


def _grid(grid: Any, where: str) -> list[Variant]:
    if not isinstance(grid, Mapping) or not grid:
        raise StudyError(f"{where}: a grid is a non-empty mapping of parameter: [values]")
    keys = list(grid)
    for k in keys:
        if not isinstance(k, str):
            raise StudyError(f"{where}: parameter {short_repr(k)} must be policy, without, config.FIELD or env.FIELD")
        if not isinstance(grid[k], list) or not grid[k]:
            raise StudyError(f"{where}: {k} must be a non-empty list of values, got {describe_value(grid[k])}")
    # Counted before the product is built: a few aliased lists can name more variants than fit in memory.
    size = math.prod(len(grid[k]) for k in keys)
    if size > MAX_EPISODES:
        raise StudyError(f"{where}: the grid has {size} combinations, more than {MAX_EPISODES}; "
                         "give fewer parameters or values")
    out = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        v: dict[str, Any] = {}
        for k, value in zip(keys, combo):
            _assign(v, k, value, where)
        label = " ".join(f"{k.split('.')[-1]}={_fmt(x)}" if k != "policy" else _fmt(x) for k, x in zip(keys, combo))
        swept = (keys[-1], combo[-1]) if len(keys) <= 2 else None
        out.append(_variant(v, f"{where} ({label})", label=label, swept=swept))
    return out
