"""docs/scenario-format.md is generated from the schema (scripts/format_reference.py) and cannot
drift: the committed page is what the script writes now, every key of the schema is described,
and every described key is one the parser accepts."""

from __future__ import annotations

import copy
import importlib.util
import json
import sys
from pathlib import Path

import pytest

import continuum_nav as cn

ROOT = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("format_reference", ROOT / "scripts" / "format_reference.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


fr = _load()


def test_committed_page_is_what_the_script_generates():
    assert (ROOT / "docs" / "scenario-format.md").read_text() == fr.render(), (
        "docs/scenario-format.md is out of date: run python scripts/format_reference.py")


def test_every_key_of_the_schema_has_a_description():
    missing = [r.key for r in fr.all_rows() if not r.description.strip()]
    assert not missing, f"add these keys to DESCRIPTIONS in scripts/format_reference.py: {missing}"


def test_every_description_names_a_key_of_the_schema():
    keys = {r.key for r in fr.all_rows()}
    stale = sorted(set(fr.DESCRIPTIONS) - keys)
    assert not stale, f"described keys that the schema does not have: {stale}"


def test_defaults_shown_are_the_parsers():
    rows = {r.key: r for r in fr.all_rows()}
    d = cn.Scenario.from_toml(fr.MINIMAL_TOML).to_dict()
    assert rows["dt"].default == json.dumps(d["dt"])
    assert rows["navigator.gain"].default == json.dumps(d["navigator"]["gain"])
    assert rows["sensor.obstacle_model"].default == json.dumps(d["sensor"]["obstacle_model"])
    assert rows["goals[].circle.radius"].default == "required"
    assert rows["goals[].position"].default.startswith("one of")
    assert rows["obstacles[].path"].default == '"once"'


def _plain(v):
    return json.loads(json.dumps(v))


def _kept(parsed, sample) -> bool:
    """``sample`` is in ``parsed`` (a table may come back with its defaults added)."""
    parsed, sample = _plain(parsed), _plain(sample)
    if isinstance(sample, dict):
        return isinstance(parsed, dict) and all(k in parsed and _kept(parsed[k], v) for k, v in sample.items())
    if isinstance(sample, list) and sample and isinstance(sample[0], dict):
        return isinstance(parsed, list) and len(parsed) == len(sample) and all(map(_kept, parsed, sample))
    return parsed == sample


def _owner(key: str):
    prefix, _, name = key.rpartition(".")
    return next(t for t in fr.TABLES if t.prefix == prefix), name


@pytest.mark.parametrize("key", sorted(fr.OPTIONAL_SAMPLES))
def test_optional_key_is_accepted_and_kept(key):
    """The sample of a documented optional key parses and is kept by the parser: alone, with one
    other optional key of its table, or standing in for a required key."""
    table, name = _owner(key)
    sample = fr.OPTIONAL_SAMPLES[key]
    siblings = [k for k in fr.OPTIONAL_SAMPLES if _owner(k)[0] is table and k != key]

    def with_keys(extra: dict, drop: str | None = None) -> dict:
        d = copy.deepcopy(table.probe)
        node = d
        for p in table.path:
            if isinstance(node, dict):
                node = node.setdefault(p, {})
            else:
                node = node[p]
        node.update(copy.deepcopy(extra))
        if drop:
            node.pop(drop, None)
        return d

    try:
        given = list(fr._get(table.probe, table.path))  # the keys the probe gives (may be required)
    except (KeyError, IndexError):
        given = []
    candidates = [with_keys({name: sample})]
    candidates += [with_keys({name: sample, _owner(k)[1]: fr.OPTIONAL_SAMPLES[k]}) for k in siblings]
    candidates += [with_keys({name: sample}, drop=k) for k in given]
    for d in candidates:
        parsed = fr._parses(d)
        if parsed is not None and _kept(fr._get(parsed, table.path).get(name), sample):
            return
    pytest.fail(f"{key} = {sample!r}: not accepted or not kept by the parser")
