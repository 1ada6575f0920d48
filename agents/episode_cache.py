"""The evaluation's episode cache (`OUT/episodes.jsonl`, agents.evaluate): one JSON line per played episode, keyed
by its job (context, overrides, policy name, what builds the policy, seed), so that `--resume` plays only what is
missing. A tuner is keyed by its content, wherever it is read from."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path


@functools.cache
def tuner_digest(folder: str) -> str:
    """What a tuner folder holds, by content (its SB3 model's bytes): a tuner retrained into the same folder, or a
    new tuner shipped in its place, is not taken for the one whose episodes a cache holds."""
    return hashlib.sha256((Path(folder) / "model.zip").read_bytes()).hexdigest()[:16]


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
        return json.dumps([context, overrides, name, spec[spec.index("@"):], seed], sort_keys=True)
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
