"""Every public name of continuum_nav and continuum_nav._core is documented, the stub's
docstrings are the compiled module's (scripts/stub_docstrings.py), its Literal types hold exactly
the values the core accepts, and the TypedDicts of continuum_nav.records name exactly the keys the
core returns."""

from __future__ import annotations

import ast
import importlib.util
import inspect
import pkgutil
import typing
from pathlib import Path

import continuum_nav as cn
import numpy as np
import pytest
from continuum_nav import _core, records
from _scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
STUB = ROOT / "python" / "continuum_nav" / "_core.pyi"


sd = load_script("scripts/stub_docstrings.py")
STUB_DOCS = sd.stub_docs(STUB.read_text())


def _documented(obj, qualname: str | None = None) -> bool:
    if isinstance(obj, property):
        obj = obj.fget
    doc = getattr(obj, "__doc__", None)
    if isinstance(doc, str) and doc.strip() and (inspect.isclass(obj) or doc != type(obj).__doc__):
        return True
    return bool(qualname and STUB_DOCS.get(qualname))  # a core name the stub documents


def _undocumented_members(cls, prefix: str) -> list[str]:
    out = []
    for name, member in vars(cls).items():
        if name.startswith("_") or name in ("__annotations__",):
            continue
        if not _documented(member, f"{prefix}.{name}"):
            out.append(f"{prefix}.{name}")
    return out


def test_every_public_name_of_the_core_is_documented_in_the_stub():
    tree = ast.parse(STUB.read_text())
    assert ast.get_docstring(tree)
    public = [n for n in _core.__all__ if not n.startswith("__") and (inspect.isclass(getattr(_core, n)) or callable(getattr(_core, n)))]
    missing = [n for n in public if n not in STUB_DOCS]
    assert not missing, f"in _core but not in the stub: {missing}"
    undocumented = sorted(q for q, doc in STUB_DOCS.items() if not doc)
    assert not undocumented, f"stub names without a docstring: {undocumented}"
    # and every public member of the runtime classes is a stub name
    for n in public:
        obj = getattr(_core, n)
        if inspect.isclass(obj):
            for m in vars(obj):
                if not m.startswith("_"):
                    assert f"{n}.{m}" in STUB_DOCS, f"{n}.{m}: in the compiled module, not in the stub"


def test_stub_docstrings_are_the_compiled_modules():
    text = STUB.read_text()
    assert sd.rewrite(text, _core) == text, "run python scripts/stub_docstrings.py"
    same = sum(1 for q in STUB_DOCS if sd.runtime_doc(_core, q) is not None)
    assert same >= 90, same  # most come from the Rust doc comments


def test_every_public_name_of_the_package_is_documented():
    missing = []
    for name in cn.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(cn, name)
        # a core class under another name (Result is SimResult): the stub documents it by its own
        qual = getattr(obj, "__name__", name)
        core = getattr(_core, qual, None) is obj
        if not _documented(obj, qual if core else None):
            missing.append(name)
        if inspect.isclass(obj):
            missing += _undocumented_members(obj, qual)
    for mod in pkgutil.walk_packages(cn.__path__, "continuum_nav."):
        if any(p.startswith("_") for p in mod.name.split(".")[1:]):
            continue
        spec = importlib.util.find_spec(mod.name)
        if spec and spec.origin and spec.origin.endswith(".py") and not ast.get_docstring(ast.parse(Path(spec.origin).read_text())):
            missing.append(mod.name)
    assert not missing, f"undocumented public names: {missing}"


def test_the_checker_sees_a_missing_docstring():
    class Bare:
        def f(self):
            pass

        @property
        def p(self):
            return 1

    assert _undocumented_members(Bare, "Bare") == ["Bare.f", "Bare.p"]
    assert "Robot.n_segments" in STUB_DOCS and _documented(_core.Robot.n_segments, "Robot.n_segments")
    assert not _documented(_core.Robot.n_segments)  # the bindings leave it bare: the stub documents it


def _literal(name: str) -> tuple[str, ...]:
    for node in ast.parse(STUB.read_text()).body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
            return tuple(ast.literal_eval(e) for e in node.value.slice.elts)
    raise AssertionError(f"{name} not in the stub")


def test_stub_literals_are_what_the_core_accepts():
    robot = cn.Robot.uniform()
    assert _literal("_Method") == tuple(_core.METHODS)
    for m in _literal("_Method"):
        assert cn.Navigator(robot, method=m).method == m
    for v in _literal("_InitState"):
        cn.MultistageEKF(robot, init_state=v)
    for v in _literal("_Profile"):
        cn.Navigator(robot, method="magnetic", profile=v)
    for v in _literal("_Priority"):
        cn.Navigator(robot, method="magnetic", priority=v)
    for key, bad in (("init_state", "bent"),):
        with pytest.raises(ValueError, match=key):
            cn.MultistageEKF(robot, **{key: bad})
    for key in ("profile", "priority", "method"):
        with pytest.raises(ValueError, match=key):
            cn.Navigator(robot, **{key: "bent"})
    plants = {cn.scenarios.get(n).plant for n in cn.scenarios.names()}
    assert plants <= set(_literal("_Plant")) and "constant-curvature" in plants
    d = cn.scenarios.get("paper-fig11-10").to_dict()
    for plant in _literal("_Plant"):
        assert cn.Scenario.from_dict({**d, "plant": {"model": plant}}).plant == plant
    assert set(_literal("_Plant")) == {"constant-curvature", "cosserat-static", "cosserat"}


def test_records_name_the_keys_the_core_returns():
    robot = cn.Robot.uniform()
    nav = cn.Navigator(robot, goal=[0.02, 0.0, 0.28])
    tip = robot.tips(np.zeros(9))[-1]
    _, info = nav.command_info(np.zeros(9), cn.Spheres([[tip[0] + 0.03, tip[1], tip[2] - 0.02, 0.01]]))
    assert set(info) == set(typing.get_type_hints(records.CommandInfo))
    assert info["mode"] in typing.get_args(records.Mode)
    assert set(info["contact"]) == set(typing.get_type_hints(records.Contact))
    _, safe = nav.safe_command_info(np.zeros(9))
    assert set(safe) == set(typing.get_type_hints(records.CommandInfo)) and safe["mode"] in typing.get_args(records.Mode)
    health = cn.MultistageEKF(robot).health
    assert set(health) == set(typing.get_type_hints(records.Health))
    assert set(health["flags"]) == set(health["counts"]) == set(typing.get_type_hints(records.HealthFlags)) == set(_core.HEALTH_FLAGS)
    metrics = _core.simulate(cn.scenarios.get("paper-fig11-10"), record=False).metrics
    assert set(metrics) == set(typing.get_type_hints(records.Metrics))
