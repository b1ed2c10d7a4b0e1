"""Nested mappings: the one deep merge of the package (scene overrides, config sections)."""

from collections.abc import Mapping


def deep_merge(base, overrides, replace=(), _path=()):
    """A new dict: ``overrides`` merged into ``base`` key by key where both hold a mapping,
    any other value (lists included) replacing. A key path in ``replace`` (a tuple of keys,
    e.g. ``("particles", "explicit")``) is replaced whole even when both hold mappings.
    Neither argument is modified."""
    out = dict(base)
    for key, value in overrides.items():
        here = _path + (key,)
        if (isinstance(value, Mapping) and isinstance(out.get(key), Mapping)
                and here not in replace):
            out[key] = deep_merge(out[key], value, replace, here)
        else:
            out[key] = value
    return out
