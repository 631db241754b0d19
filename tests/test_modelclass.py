"""The model's `dataclass` (scene/modelclass.py) behaves as the standard
library's: same repr, same equality, same hashability, on the model's own
classes and on the cases dataclasses handles specially."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from dataclasses import field

import numpy as np
import pytest

from sceneport.scene import modelclass

# Run in a child: every model class is built (its required fields 0.5) and
# described by its repr, equality with a copy and with a changed
# copy, equality with another class's object, and hashability. With
# STDLIB set, the model is first made with dataclasses.dataclass itself.
_DESCRIBE = r"""
import copy, dataclasses, inspect, json, re, sys
if sys.argv[1] == "stdlib":
    import sceneport.scene.modelclass as mc
    mc.dataclass = dataclasses.dataclass
import sceneport.scene as S
out = {}
for name in sorted(dir(S)):
    cls = getattr(S, name)
    if not (inspect.isclass(cls) and dataclasses.is_dataclass(cls) and cls.__module__.startswith("sceneport.scene")):
        continue
    required = [f for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING]
    try:
        a = cls(*[0.5] * len(required))  # e.g. RGB(0.5, 0.5, 0.5)
    except (TypeError, ValueError):
        out[name] = "cannot make"
        continue
    b = copy.deepcopy(a)
    changed = copy.deepcopy(a)
    flds = [f for f in dataclasses.fields(cls) if isinstance(getattr(a, f.name), (str, int, float))]
    if flds:
        object.__setattr__(changed, flds[0].name, "changed")  # frozen ones too
    try:
        eq = [a == b, a == changed, a == object(), a != b]
    except ValueError as e:  # numpy fields: the truth value of an array
        eq = str(e)
    try:
        hashable = [hash(a) == hash(b), hash(a) == hash(changed)]
    except TypeError:
        hashable = False
    out[name] = [cls.__dataclass_params__.frozen, re.sub(" at 0x[0-9a-f]+", " at 0x", repr(a)), eq, hashable, cls.__hash__ is None, cls.__match_args__]
print(json.dumps(out, sort_keys=True))
"""


def _describe(mode: str) -> dict:
    r = subprocess.run([sys.executable, "-c", _DESCRIBE, mode], capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def test_model_classes_as_with_stdlib_dataclass():
    ours, stdlib = _describe("ours"), _describe("stdlib")
    assert len(ours) > 50  # every model class, not an empty listing
    assert sum(1 for v in ours.values() if v != "cannot make") > 50
    assert ours == stdlib


def _pair(body):
    """The same class body made by dataclasses.dataclass and by ours."""
    return dataclasses.dataclass(body()), modelclass.dataclass(body())


def test_repr_eq_hash_fields_options():
    def body():
        class Light:
            name: str = ""
            power: float = 1.0
            hidden: list = field(default_factory=list, repr=False)
            cache: dict = field(default_factory=dict, compare=False)
        return Light

    for cls in _pair(body):
        assert repr(cls("a", 2.0, [1], {})).endswith(".Light(name='a', power=2.0, cache={})")
        assert cls("a") == cls("a", cache={"x": 1})  # compare=False field ignored
        assert cls("a") != cls("a", hidden=[1])  # repr=False still compared
        assert cls("a").__eq__(1) is NotImplemented
        with pytest.raises(TypeError):
            hash(cls())


def test_subclass_own_methods_recursion_and_arrays():
    std, ours = _pair(lambda: type("Node", (), {"__annotations__": {"child": "object", "m": "object"},
                                                "child": None, "m": None}))
    for cls in (std, ours):
        n = cls()
        n.child = n  # a cycle: shown as ... not infinite recursion
        assert repr(n) == "Node(child=..., m=None)"
        with pytest.raises(ValueError):  # numpy fields compare as tuples do
            cls(m=np.eye(2)) == cls(m=np.eye(2))

    for decorator in (dataclasses.dataclass, modelclass.dataclass):
        @decorator
        class Base:
            a: int = 0

            def __repr__(self):
                return "own"

            def __hash__(self):
                return 7

        @decorator
        class Child(Base):
            b: int = 1

        assert repr(Base()) == "own" and hash(Base()) == 7  # the body's methods are kept
        assert repr(Child()).endswith("<locals>.Child(a=0, b=1)")
        assert Child() != Base() and Child.__hash__ is None
        frozen = decorator(frozen=True)(type("F", (), {"__annotations__": {"x": "int"}}))
        assert hash(frozen(1)) == hash(frozen(1)) and frozen(1) == frozen(1)
