"""The evaluation's episode cache (`OUT/episodes.jsonl`, agents.evaluate): one JSON line per played episode, keyed
by its job (context, overrides, policy name, what builds the policy, seed), so that `--resume` plays only what is
missing. A tuner is keyed by its content, wherever it is read from."""

from __future__ import annotations

import functools
import hashlib
import json
import types
import typing
import warnings
from pathlib import Path

from pydantic import BaseModel

from controllers.params import ControllerParams
from quadmanip_gym.config import EnvConfig
from quadmanip_gym.errors import UserError

TUNER_FILES = ("model.zip", "vecnormalize.pkl", "meta.json")  # what its actions depend on (weights, statistics, origin)


def tuner_digest(folder: str) -> str:
    """What a tuner folder holds, by content (the files its actions depend on): a tuner retrained into the same
    folder, or a new tuner shipped in its place, is not taken for the one whose episodes a cache holds."""
    paths = [Path(folder) / name for name in TUNER_FILES]
    return _digest(tuple(str(p) for p in paths), tuple(_stamp(p) for p in paths))


def _stamp(path: Path) -> tuple[int, int] | None:
    try:
        stat = path.stat()
    except FileNotFoundError:
        return None
    return stat.st_mtime_ns, stat.st_size


@functools.cache
def _digest(paths: tuple[str, ...], stamps: tuple) -> str:  # memoised by the files' stamps: rewritten, re-read
    h = hashlib.sha256()
    for path, stamp in zip(paths, stamps):
        if stamp is not None:
            h.update(_tuner_bytes(Path(path)))
    return h.hexdigest()[:16]


def _tuner_bytes(path: Path) -> bytes:
    """A file's part of the digest; of meta.json only the action origin (its other entries, e.g. the wall time, do
    not change what the tuner plays)."""
    if path.name != "meta.json":
        return path.read_bytes()
    return json.dumps(json.loads(path.read_text()).get("action_origin"), sort_keys=True).encode()


def job_key(job: tuple) -> str:
    """A job's key in the cache: a tuner by its content alone, so that the same tuner found in another folder (a
    sweep's best, then shipped; another checkout) does not play its episodes again and a new one in an old one's
    folder does."""
    context, overrides, name, spec, seed = job
    if name == "tuner":
        spec = "@" + tuner_digest(spec)
    return json.dumps([context, overrides, name, spec, seed], sort_keys=True)


def stored_key(key: str) -> str | None:
    """A cache row's key as `job_key` makes it today, or None for a tuner's row that names no content (written
    before tuners were keyed by it: which tuner played it is unknown, so it is played again). Rows that named a
    tuner by its folder and content (session 21) are keyed by the content."""
    context, overrides, name, spec, seed = json.loads(key)
    if name == "tuner":
        if "@" not in spec:
            return None
        return json.dumps([context, overrides, name, spec[spec.rindex("@"):], seed], sort_keys=True)
    return job_key((context, overrides, name, spec, seed))


def read_cache(path: Path) -> dict[str, dict]:
    """Job key -> episode result of every row in the cache file that still names its job (none if no file)."""
    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                key = stored_key(row["key"])
                if key is not None:
                    done[key] = row["result"]
    return done


def played_config(env_id: str, env_kwargs: dict | None = None) -> dict:
    """What the episodes of an evaluation are played in, as JSON: the env config and the controller's settings it
    makes (configs/controller.yaml with the robot's, the env's and `controller_overrides` keys), `controller_params`."""
    from quadmanip_gym.envs.factory import controller_params, env_config
    from quadmanip_gym.robots import DEFAULT_ROBOT, load_robot_config

    kwargs = env_kwargs or {}
    cfg = env_config(env_id, kwargs)
    params = controller_params(load_robot_config(kwargs.get("robot", DEFAULT_ROBOT)), cfg,
                               kwargs.get("controller_config", "controller"), kwargs.get("controller_overrides"))
    return cfg.model_dump(mode="json") | {"controller_params": params.model_dump(mode="json")}


def check_config(cache: Path, config: dict, resume: bool) -> None:
    """Record beside the cache (`<cache>.env.json`) the env config its episodes are played in, and refuse to resume
    a cache played in another: its rows would stand for other episodes under the same keys (another action box
    maps the same action values to other gains; another plant or reward scores them otherwise). A cache from
    before the record is taken as played in this config (a campaign's README says at which commit it was), and a
    setting the record lacks (one added since, the env's or the controller's) as played at its default; one
    without the controller's settings (from before session 32, when they were first recorded) as played with
    today's, said in a warning."""
    record = cache.with_name(cache.name + ".env.json")
    if resume and record.exists():
        played = _filled(EnvConfig, json.loads(record.read_text()))
        if "controller_params" in played:
            played["controller_params"] = _filled(ControllerParams, played["controller_params"])
        if "controller_params" in config and "controller_params" not in played:
            warnings.warn(f"{record} does not record the controller's settings (written before they were): its "
                          f"episodes are taken as played with today's (configs/controller.yaml)", stacklevel=2)
            played["controller_params"] = config["controller_params"]
        changed = sorted(k for k in played.keys() | config.keys() if played.get(k) != config.get(k))
        if changed:
            raise UserError(f"{cache} was played in another env config (differing: {', '.join(changed)}; "
                            f"recorded in {record}): resume it with that config, or evaluate into another --out")
    record.write_text(json.dumps(config, indent=1, sort_keys=True))


def _filled(model: type[BaseModel], data: dict) -> dict:
    """`data` (a `model_dump(mode="json")` of `model`, maybe older) with the settings it lacks that have a default, at
    it, nested sections' too (e.g. a reward weight or a swing setting added since)."""
    out = dict(data)
    for name, field in model.model_fields.items():
        section = _section(field.annotation)
        missing_section = name not in out and section is field.annotation  # (an optional one stays absent)
        if section is not None and (isinstance(out.get(name), dict) or missing_section):
            out[name] = _filled(section, out.get(name, {}))
        elif name not in out and isinstance(field.default, (bool, int, float, str)):
            out[name] = field.default
    return out


def _section(annotation):
    """The settings model an annotation is (itself, or `Model | None`), else None (a union of models, whose dump
    says nothing of which, is not one)."""
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType) and len(args) == 2 and type(None) in args:
        annotation = next(a for a in args if a is not type(None))
    return annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
