"""References of the form "module:attr": how a declaration points at code it does not import (an env class, an expert)."""

import importlib


def resolve(ref):
    """The object named by a "package.module:attr" reference (a callable or class is returned as is)."""
    if not isinstance(ref, str):
        return ref
    module_name, sep, attr = ref.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"reference {ref!r}: expected 'package.module:attribute'")
    try:
        obj = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        raise ValueError(f"reference {ref!r}: cannot import {module_name!r} ({e})") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"reference {ref!r}: module {module_name!r} has no attribute {attr!r}") from None
    return obj
