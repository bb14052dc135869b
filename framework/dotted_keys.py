"""Dotted keys into scene data: ``control.stress``, ``models.2.kn``, ``models.lubrication.mode``.

One parser for every place that names a scene field by a path: ``loopdem run
--set KEY=VALUE`` (:func:`framework.config.load_scene`) and the ``set``,
``grid``, ``points`` and ``derived`` keys of sweep files (:mod:`workflows.sweep`).
A list entry is named by its index or by its ``type`` (which survives
reordering the models). Errors name the key and what is wrong with it.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from framework.errors import ConfigError

#: A dotted key: identifiers or list indices separated by dots.
KEY_PATTERN = re.compile(r"^[A-Za-z_]\w*(\.\w+)*$")


def check_key(key: str) -> str:
    """Return ``key`` if it is a dotted key; raise ValueError naming it otherwise.

    Examples
    --------
    >>> check_key("models.2.kn")
    'models.2.kn'
    """
    if not isinstance(key, str) or not KEY_PATTERN.match(key):
        raise ValueError(f"{key!r} is not a dotted key such as 'control.stress' or 'models.2.kn'")
    return key


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _child(node: Any, part: str, key: str, parent: str, create: bool) -> Any:
    where = f"{parent!r}" if parent else "the top level"
    if isinstance(node, list):
        if part.isdigit():
            index = int(part)
            if index >= len(node):
                raise ConfigError(
                    f"key {key!r}: index {index} is beyond the {len(node)} entries of {where}"
                )
            return node[index]
        matches = [x for x in node if isinstance(x, dict) and x.get("type") == part]
        if len(matches) != 1:
            kinds = [x.get("type") for x in node if isinstance(x, dict)]
            raise ConfigError(
                f"key {key!r}: {len(matches)} entries of type {part!r} in {where} (types "
                f"here: {kinds}); name the entry by its index instead"
            )
        return matches[0]
    if not isinstance(node, dict):
        raise ConfigError(
            f"key {key!r}: {where} is a value ({_describe(node)}), not a mapping with {part!r}"
        )
    if part not in node:
        if not create:
            raise ConfigError(f"key {key!r}: the scene has no {part!r} in {where}")
        node[part] = {}
    return node[part]


def get_key(data: Any, key: str) -> Any:
    """The value at a dotted key of raw scene data (list entries by index or ``type``).

    Parameters
    ----------
    data : dict
        Scene mapping.
    key : str
        Dotted key, e.g. ``"models.linear_spring_contact.kn"``.

    Returns
    -------
    Any
        The value.

    Examples
    --------
    >>> get_key({"models": [{"type": "stokes_drag"}, {"type": "c", "kn": 5}]}, "models.c.kn")
    5
    """
    node = data
    parent = ""
    for part in key.split("."):
        node = _child(node, part, key, parent, create=False)
        parent = f"{parent}.{part}" if parent else part
    return node


def set_key(data: Any, key: str, value: Any) -> None:
    """Set a dotted key of raw scene data in place (missing mappings are created).

    Parameters
    ----------
    data : dict
        Scene mapping, changed in place.
    key : str
        Dotted key; list entries by index or ``type``.
    value : Any
        New value (deep-copied).

    Raises
    ------
    ConfigError
        When the key is malformed, an index is beyond its list, no (or more than
        one) list entry has the type, or a part lies below a plain value.

    Examples
    --------
    >>> scene = {"seed": 1, "models": [{"type": "stokes_drag"}, {"type": "c", "kn": 5}]}
    >>> set_key(scene, "models.c.kn", 30)
    >>> scene["models"][1]
    {'type': 'c', 'kn': 30}
    >>> set_key(scene, "seed.x", 1)
    Traceback (most recent call last):
    ...
    framework.errors.ConfigError: key 'seed.x': 'seed' is a value (1), not a mapping with 'x'
    """
    try:
        check_key(key)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    parts = key.split(".")
    node = data
    parent = ""
    for part in parts[:-1]:
        node = _child(node, part, key, parent, create=True)
        parent = f"{parent}.{part}" if parent else part
    last = parts[-1]
    if isinstance(node, list):
        target = _child(node, last, key, parent, create=False)
        node[next(k for k, x in enumerate(node) if x is target)] = copy.deepcopy(value)
    elif isinstance(node, dict):
        node[last] = copy.deepcopy(value)
    else:
        where = f"{parent!r}" if parent else "the top level"
        raise ConfigError(
            f"key {key!r}: {where} is a value ({_describe(node)}), not a mapping with {last!r}"
        )


def index_path(data: Any, key: str) -> str:
    """A dotted key with its list entries named by index, as validation errors name them.

    Parameters
    ----------
    data : dict
        Scene mapping holding the key.
    key : str
        Dotted key; list entries by index or ``type``.

    Returns
    -------
    str
        The same key with every list entry by its index; ``key`` unchanged where
        it does not resolve.

    Examples
    --------
    >>> index_path({"models": [{"type": "stokes_drag"}, {"type": "c", "kn": 5}]}, "models.c.kn")
    'models.1.kn'
    """
    parts: list[str] = []
    node = data
    for part in key.split("."):
        if isinstance(node, list) and not part.isdigit():
            found = [k for k, x in enumerate(node) if isinstance(x, dict) and x.get("type") == part]
            if len(found) != 1:
                return key
            parts.append(str(found[0]))
            node = node[found[0]]
            continue
        parts.append(part)
        if isinstance(node, list) and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict):
            node = node.get(part)
        else:
            node = None
    return ".".join(parts)
