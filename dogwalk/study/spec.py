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
      - {parameter: config.t_o, values: [1, 2, 4, 8], policies: [dog_walking, ibvs]}
    grid:                             # or the full product of several parameters
      policy: [dog_walking, ibvs]
      env.sensor_noise: [false, true]

Every unknown key, field, mechanism or policy is refused with a :class:`StudyError` naming it and what
is allowed; so is a study that expands to no variant.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Final

import yaml

from dogwalk import registry
from dogwalk.errors import EvaluationError
from dogwalk.families import resolve_scenario
from dogwalk_baselines.ibvs import BASELINE_OFF
from dogwalk_env.config import EnvConfig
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
            return registry.get(self.policy)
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
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise StudyError(f"{value}: cannot read the study file ({exc})") from None
        where = str(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise StudyError(f"{where}: not valid YAML ({' '.join(str(exc).split())})") from None
    return parse_study(data, where)


def parse_study(data: Any, where: str = "study") -> Study:
    """Validate a study document (the parsed YAML)."""
    if not isinstance(data, Mapping):
        raise StudyError(f"{where}: a study is a mapping with keys {list(_TOP_KEYS)}, got {type(data).__name__}")
    _check_keys(data, _TOP_KEYS, where)
    name = str(data.get("name") or Path(where).stem)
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
            raise StudyError(f"{where}: families[{k}] {fam!r}: {' '.join(str(exc).split())}") from None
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
                  description=" ".join(str(data.get("description", "")).split()))
    _check_total(study)
    return study


def _as_list(value: Any, where: str) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise StudyError(f"{where} must be a list, got {type(value).__name__}")
    return value


def _check_keys(data: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    unknown = sorted(str(k) for k in data if k not in allowed)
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
        raise StudyError(f"{where}: a variant is a mapping with keys {list(_VARIANT_KEYS)}")
    _check_keys(entry, _VARIANT_KEYS, where)
    policy = entry.get("policy", "dog_walking")
    if not isinstance(policy, str) or policy not in registry.policy_names():
        raise StudyError(f"{where}: policy {policy!r} unknown; known: {registry.policy_names()}")
    off = entry.get("without") or []
    if not isinstance(off, list) or not all(isinstance(o, str) for o in off):
        raise StudyError(f"{where}: without must be a list of switches from {list(SWITCHES)}")
    bad = sorted(set(off) - set(SWITCHES))
    if bad:
        raise StudyError(f"{where}: unknown switch(es) {bad}; allowed: {list(SWITCHES)}")
    config = entry.get("config") or {}
    env = entry.get("env") or {}
    for name, value, kind in (("config", config, dict), ("env", env, dict)):
        if not isinstance(value, kind):
            raise StudyError(f"{where}: {name} must be a mapping of field: value")
    if (config or set(off) & set(MECHANISMS)) and policy not in CONFIGURABLE:
        raise StudyError(f"{where}: policy {policy!r} takes no config or mechanism switches (only {list(CONFIGURABLE)})")
    _check_config(config, f"{where}: config")
    _check_env(env, f"{where}: env")
    name = label or entry.get("name") or _auto_label(policy, off, config, env)
    return Variant(label=str(name), policy=policy, off=tuple(sorted(set(off))), config=tuple(sorted(config.items())),
                   env=tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in env.items())), swept=swept)


def variant_from_overrides(overrides: Mapping[str, Any], label: str) -> Variant:
    """A variant back from :meth:`Variant.overrides` (what a record's ``replay`` carries), validated."""
    if not isinstance(overrides, Mapping):
        raise StudyError(f"variant overrides must be a mapping, got {type(overrides).__name__}")
    return _variant({"name": label, **overrides}, f"variant {label!r}")


def _check_config(config: Mapping[str, Any], where: str) -> None:
    known = DogWalkingConfig.field_names()
    unknown = sorted(set(config) - set(known))
    if unknown:
        raise StudyError(f"{where}: unknown DogWalkingConfig field(s) {unknown}; allowed: {list(known)}")
    try:
        DogWalkingConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in config.items()})
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{where}: {exc}") from None


def _check_env(env: Mapping[str, Any], where: str) -> None:
    known = [f.name for f in dataclasses.fields(EnvConfig)]
    unknown = sorted(set(env) - set(known) - set(ENV_EXTRA))
    if unknown:
        raise StudyError(f"{where}: unknown env setting(s) {unknown}; allowed: EnvConfig fields {known} and "
                         f"{list(ENV_EXTRA)}")
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in env.items() if k not in ENV_EXTRA}
    try:
        EnvConfig(**fields)
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{where}: {exc}") from None
    if "sensor_noise" in env and not isinstance(env["sensor_noise"], bool):
        raise StudyError(f"{where}: sensor_noise must be true or false, got {env['sensor_noise']!r}")
    if "noise_scale" in env:
        s = env["noise_scale"]
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not (0 <= s <= 20 and math.isfinite(s)):
            raise StudyError(f"{where}: noise_scale must be a number in [0, 20], got {s!r}")
    if "current" in env:
        c = env["current"]
        if (not isinstance(c, list) or len(c) != 3
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in c)
                or math.hypot(*c) > MAX_CURRENT):
            raise StudyError(f"{where}: current must be [x, y, z] in m/s with a speed <= {MAX_CURRENT}, got {c!r}")


def _auto_label(policy: str, off: Sequence[str], config: Mapping[str, Any], env: Mapping[str, Any]) -> str:
    parts = [policy] + [f"no {o}" for o in sorted(off)] + [f"{k}={_fmt(v)}" for k, v in sorted(config.items())]
    parts += [f"{k}={_fmt(v)}" for k, v in sorted(env.items())]
    return " ".join(parts)


def _fmt(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_fmt(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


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
        raise StudyError(f"{where}: a sweep is a mapping with keys ['parameter', 'values', 'policies', 'without', 'env']")
    _check_keys(entry, ("parameter", "values", "policies", "without", "env"), where)
    parameter, values = entry.get("parameter"), entry.get("values")
    if not isinstance(parameter, str):
        raise StudyError(f"{where}: parameter must be a string such as config.t_o or env.noise_scale")
    if not isinstance(values, list) or not values:
        raise StudyError(f"{where}: values must be a non-empty list")
    policies = entry.get("policies") or ["dog_walking"]
    # A sweep with its own preset says so in its labels, so one study can sweep a parameter in both presets.
    preset = (entry.get("env") or {}).get("preset") if isinstance(entry.get("env"), Mapping) else None
    tail = f" ({preset})" if preset is not None else ""
    out = []
    for policy in policies:
        for value in values:
            v: dict[str, Any] = {"policy": policy, "without": list(entry.get("without") or []),
                                 "env": dict(entry.get("env") or {})}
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
        if not isinstance(grid[k], list) or not grid[k]:
            raise StudyError(f"{where}: {k} must be a non-empty list of values")
    out = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        v: dict[str, Any] = {}
        for k, value in zip(keys, combo):
            _assign(v, str(k), value, where)
        label = " ".join(f"{k.split('.')[-1]}={_fmt(x)}" if k != "policy" else str(x) for k, x in zip(keys, combo))
        swept = (str(keys[-1]), combo[-1]) if len(keys) <= 2 else None
        out.append(_variant(v, f"{where} ({label})", label=label, swept=swept))
    return out
