"""The model's `dataclass`: the standard library's, with the same results,
cheaper to create.

`dataclasses.dataclass` compiles each method it generates with exec() when a
class is created (CPython 3.11 Lib/dataclasses.py, `_create_fn`): __init__,
__repr__ and __eq__ for each of the model's classes, which made the model's
import the largest part of the command line's own start-up. Here __init__ is
still generated (it differs per class and is the one called often), while
__repr__ and __eq__ are closures over the class's field names, with the
results of the generated ones (Lib/dataclasses.py `_repr_fn`, `_cmp_fn`,
`_hash_action`):

- repr: ``QualName(a=..., b=...)`` over the fields with ``repr=True``, and
  ``...`` for an object already being shown further up (`recursive_repr`);
- ``==``: the tuples of the fields with ``compare=True`` of two objects of the
  same class, NotImplemented for another class;
- __hash__ is None (unhashable), as for any non-frozen dataclass with eq;
  with ``frozen=True``, the hash of the tuple of the fields with
  ``compare=True`` (and ``hash`` None or True); dataclasses still makes a
  frozen class's __setattr__ and __delattr__;
- a __repr__, __eq__ or __hash__ written in the class body is kept.

The one visible difference is `__dataclass_params__.repr`/`.eq` (False).
A class given other options is made by `dataclasses.dataclass` itself."""

from __future__ import annotations

import dataclasses
import operator
import reprlib


def dataclass(cls=None, /, **options):
    """`@dataclass`, `@dataclass(frozen=True)` or `@dataclass(**options)`, as
    `dataclasses.dataclass`."""
    if options and options != {"frozen": True}:
        return dataclasses.dataclass(cls, **options)
    frozen = bool(options)
    if cls is None:
        return lambda c: _model_class(c, frozen)
    return _model_class(cls, frozen)


def _model_class(cls, frozen: bool):
    own = cls.__dict__
    keep_repr, keep_eq = "__repr__" in own, "__eq__" in own
    own_hash = own.get("__hash__", dataclasses.MISSING)
    # A body that defines __eq__ gets __hash__ = None from Python itself.
    explicit_hash = not (own_hash is dataclasses.MISSING or (own_hash is None and keep_eq))
    cls = dataclasses.dataclass(cls, repr=False, eq=False, frozen=frozen)
    fields = dataclasses.fields(cls)
    if not keep_repr:
        cls.__repr__ = _repr_function(cls, tuple(f.name for f in fields if f.repr))
    if not keep_eq:
        cls.__eq__ = _eq_function(cls, tuple(f.name for f in fields if f.compare))
    if not explicit_hash:  # Lib/dataclasses.py _hash_action with eq: _hash_add if frozen, else _hash_set_none
        hashed = tuple(f.name for f in fields if (f.compare if f.hash is None else f.hash))
        cls.__hash__ = _hash_function(cls, hashed) if frozen else None
    return cls


def _getter(names: tuple[str, ...]):
    """obj -> the tuple of its attributes `names`, the tuple the generated
    methods build (a tuple for one name too: tuples compare items by
    identity first)."""
    if len(names) >= 2:
        return operator.attrgetter(*names)  # in C: the methods stay close to the generated ones' speed
    if names:
        get = operator.attrgetter(names[0])
        return lambda obj: (get(obj),)
    return lambda obj: ()


def _repr_function(cls, names: tuple[str, ...]):
    values = _getter(names)

    @reprlib.recursive_repr()
    def __repr__(self):
        return self.__class__.__qualname__ + "(" + ", ".join(
            f"{name}={value!r}" for name, value in zip(names, values(self))) + ")"
    __repr__.__qualname__ = f"{cls.__qualname__}.__repr__"
    return __repr__


def _eq_function(cls, names: tuple[str, ...]):
    values = _getter(names)

    def __eq__(self, other):
        if other.__class__ is self.__class__:
            return values(self) == values(other)
        return NotImplemented
    __eq__.__qualname__ = f"{cls.__qualname__}.__eq__"
    return __eq__


def _hash_function(cls, names: tuple[str, ...]):
    values = _getter(names)

    def __hash__(self):
        return hash(values(self))
    __hash__.__qualname__ = f"{cls.__qualname__}.__hash__"
    return __hash__
