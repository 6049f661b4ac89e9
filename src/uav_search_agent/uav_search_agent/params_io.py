"""Flat parameter names <-> the nested parameter dataclasses (ROS-free).

ROS parameters and YAML files use dotted names, e.g. ``mpc.alpha1`` or
``dynamics.period``. Every default lives in the dataclasses, every meaning and
range in a Doc; this module maps names and types, checks values against their
Doc's range (``check_ranges``, which every ``validate()`` calls) and raises
ValueError with the offending name.
"""
from dataclasses import dataclass, fields, is_dataclass, replace
import math

import yaml


@dataclass(frozen=True)
class Doc:
    """What a parameter means, its unit and its range [lo, hi], both ends
    included: of the number, or of every number of a list. Integer ends
    (``1``, not ``1.0``) mean an integer parameter. ``derived``: the parameter
    this value is made from; it is then not a parameter of its own."""
    text: str
    unit: str = ""
    lo: float = None
    hi: float = None
    derived: str = ""

    def describe(self):
        return f"{self.text} ({self.unit})" if self.unit else self.text

    def range_text(self):
        return "" if self.lo is None else f"[{self.lo:g}, {self.hi:g}]"


def check_ranges(obj, docs, prefix=""):
    """``obj`` (a parameter dataclass) if each of its fields documented in ``docs``
    as ``prefix`` + name holds its type and lies in the Doc's range; else
    ValueError naming the parameter. Booleans must be true or false."""
    for f in fields(obj):
        name, v = prefix + f.name, getattr(obj, f.name)
        doc = docs.get(name)
        if f.type is bool and not isinstance(v, bool):
            raise ValueError(f"{name} must be true or false, got {v!r}")
        if doc is None or doc.lo is None:
            continue
        integer = isinstance(doc.lo, int) and isinstance(doc.hi, int)
        if not all(_in_range(x, doc.lo, doc.hi, integer) for x in _numbers(v)):
            kind = "integer" if integer else "number"
            what = f"{kind}s each" if isinstance(v, (list, tuple)) else "an integer" if integer else "a number"
            unit = f" {doc.unit}" if doc.unit else ""
            raise ValueError(f"{name} must be {what} in {doc.range_text()}{unit}, got {v!r}")
    return obj


def _numbers(v):
    if isinstance(v, (list, tuple)):
        return [x for item in v for x in _numbers(item)]
    return [v]


def _in_range(x, lo, hi, integer):
    if isinstance(x, bool) or not isinstance(x, int if integer else (int, float)):
        return False
    return lo <= x <= hi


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


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader refusing a key twice in one mapping (PyYAML would keep the last)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                mark = key_node.start_mark
                raise ValueError(f"{mark.name}:{mark.line + 1}: duplicate key {key!r}")
            seen.add(key)
        return super().construct_mapping(node, deep)


def load_yaml(path):
    """The YAML document of the file ``path``; ValueError naming the file, line
    and key if a mapping holds a key twice, or the file and line of invalid YAML."""
    with open(path) as f:
        try:
            return yaml.load(f, Loader=_UniqueKeyLoader)
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else path
            raise ValueError(f"{where}: invalid YAML: {exc.problem or exc.context}") from None
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: invalid YAML: {exc}") from None


def read_params_file(path, block="/**"):
    """{dotted name: value} of one block of a ROS 2 parameter file (``<block>:
    ros__parameters: {...}``, nested groups joined with dots), as ``--params-file`` reads it."""
    doc = load_yaml(path) or {}
    if not isinstance(doc, dict) or not isinstance(doc.get(block) or {}, dict) or not isinstance(
            (doc.get(block) or {}).get("ros__parameters") or {}, dict):
        raise ValueError(f"{path}: not a ROS 2 parameter file ({block}: ros__parameters: {{name: value}})")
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
