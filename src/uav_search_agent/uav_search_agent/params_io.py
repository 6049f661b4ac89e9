"""Flat parameter names <-> the nested parameter dataclasses (ROS-free).

ROS parameters and YAML files use dotted names, e.g. ``mpc.alpha1`` or
``dynamics.period``. Every default lives in the dataclasses; this module only
maps names and types, and raises ValueError with the offending name.
"""
from dataclasses import dataclass, fields, is_dataclass, replace
import math

import yaml


@dataclass(frozen=True)
class Doc:
    """What a parameter means, its unit and, for a number, its range [lo, hi]."""
    text: str
    unit: str = ""
    lo: float = None
    hi: float = None

    def describe(self):
        return f"{self.text} ({self.unit})" if self.unit else self.text


def undocumented(names, docs):
    """The names in ``names`` that ``docs`` does not describe (for tests and start-up)."""
    return sorted(set(names) - set(docs))


def flatten(obj, prefix=""):
    """{dotted name: value} of a (nested) parameter dataclass; tuples become lists."""
    out = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        name = f"{prefix}{f.name}"
        if is_dataclass(v):
            out.update(flatten(v, name + "."))
        elif isinstance(v, tuple) and v and isinstance(v[0], tuple):
            out[name] = [float(x) for x in v[0]]   # nested tuples (input levels): one list for every step
        elif isinstance(v, tuple):
            out[name] = list(v)
        else:
            out[name] = v
    return out


def read_params_file(path, block="/**"):
    """{dotted name: value} of one block of a ROS 2 parameter file (``<block>:
    ros__parameters: {...}``, nested groups joined with dots), as ``--params-file`` reads it."""
    with open(path) as f:
        doc = yaml.safe_load(f) or {}
    out = {}

    def walk(d, prefix):
        for k, v in d.items():
            if isinstance(v, dict):
                walk(v, f"{prefix}{k}.")
            else:
                out[prefix + k] = v
    walk((doc.get(block) or {}).get("ros__parameters") or {}, "")
    return out


def write_params_file(path, values, block="/**"):
    """Write {dotted name: value} as one block of a ROS 2 parameter file, the
    inverse of read_params_file."""
    tree = {}
    for name, value in sorted(values.items()):
        *groups, leaf = name.split(".")
        node = tree
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = list(value) if isinstance(value, tuple) else value
    with open(path, "w") as f:
        yaml.safe_dump({block: {"ros__parameters": tree}}, f, sort_keys=False)


def build(default, values, prefix=""):
    """``default`` with the entries of ``values`` (dotted names) applied, validated."""
    known = flatten(default, prefix)
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown parameter(s): {', '.join(unknown)}")
    return _apply(default, values, prefix)


def _apply(obj, values, prefix):
    changes = {}
    for f in fields(obj):
        name = f"{prefix}{f.name}"
        cur = getattr(obj, f.name)
        if is_dataclass(cur):
            changes[f.name] = _apply(cur, values, name + ".")
        elif name in values:
            changes[f.name] = _coerce(name, cur, values[name], obj)
    out = replace(obj, **changes)
    return out.validate() if hasattr(out, "validate") else out


def _coerce(name, current, value, owner):
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return value
    if isinstance(current, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        return value
    if isinstance(current, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
        return float(value)
    if isinstance(current, str):
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string, got {value!r}")
        return value
    if isinstance(current, tuple):
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{name} must be a list, got {value!r}")
        like = current[0] if current and not isinstance(current[0], tuple) else 0.0    # ints stay ints
        vals = [_coerce(name, like, v, owner) for v in value]
        if current and isinstance(current[0], tuple):
            return (tuple(vals),)        # one list: the same levels at every step (see MpcParams)
        return tuple(vals)
    raise ValueError(f"{name}: unsupported parameter type {type(current).__name__}")
