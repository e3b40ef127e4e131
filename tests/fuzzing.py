"""Shared machinery of the fuzz tests: settings, hostile values, mutations, one-line checks."""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

# The scalars every file's GENERIC list starts with: any float (NaN, infinities), int, short text.
GENERIC_SCALARS = [
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(),
    st.text(max_size=5),
]


def fuzz_settings(max_examples: int, *, fixtures: bool = False) -> settings:
    """Settings of a fuzz test: the same examples every run, and a hang fails the test.

    Args:
        max_examples: How many examples the test draws.
        fixtures: Whether the test takes a function-scoped fixture such as ``capsys``.

    Returns:
        The settings, to use as a decorator or a parent.
    """
    checks = [HealthCheck.too_slow, HealthCheck.data_too_large]
    if fixtures:
        checks.append(HealthCheck.function_scoped_fixture)
    return settings(
        derandomize=True,
        max_examples=max_examples,
        deadline=3000,  # ms per example: a hang fails the test
        suppress_health_check=checks,
        database=None,
    )


@st.composite
def hostile_values(
    draw: st.DrawFn, special: Sequence[Any], generic: Sequence[st.SearchStrategy]
) -> Any:
    """A bad value: mostly the listed edge cases (copied, so mutations stay local).

    Args:
        draw: Hypothesis's draw function (given by ``st.composite``).
        special: The edge cases, each drawn twice as often as each generic strategy.
        generic: Strategies of further bad values.

    Returns:
        A strategy of bad values (calling the function gives the strategy).
    """
    kind = draw(st.integers(0, 2 * len(special) + len(generic) - 1))
    if kind < 2 * len(special):
        return copy.deepcopy(special[kind // 2])
    return draw(generic[kind - 2 * len(special)])


def key_paths(obj: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into a JSON tree, the root included.

    Args:
        obj: The tree (dicts, lists and leaves).
        prefix: The path of ``obj`` itself.

    Returns:
        The paths, each a tuple of keys and indexes, the root's first.
    """
    out = [prefix]
    if isinstance(obj, dict):
        for key, value in obj.items():
            out += key_paths(value, (*prefix, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            out += key_paths(value, (*prefix, i))
    return out


def _one_in(draw: st.DrawFn, n: int | None) -> bool:
    """True one time in ``n`` (1: always, drawing nothing; None: never)."""
    return n is not None and (n == 1 or draw(st.integers(0, n - 1)) == 0)


@st.composite
def mutations(
    draw: st.DrawFn,
    documents: st.SearchStrategy,
    hostile: st.SearchStrategy,
    extra_keys: Sequence[Any],
    *,
    replace_weight: int = 2,
    favoured: Callable[[Any, tuple], bool] | None = None,
    replace_root_one_in: int | None = 1,
) -> Any:
    """A document with 1-3 mutations: a value replaced, a key deleted or added.

    Args:
        draw: Hypothesis's draw function (given by ``st.composite``).
        documents: The strategy of valid documents to mutate.
        hostile: The strategy of the values put in.
        extra_keys: The keys an "add" puts into a dict (a list gets a value appended).
        replace_weight: How many times as often a replacement is drawn as a delete or add.
        favoured: A test of ``(document, path)``; half the time the path is drawn among
            those that pass it (where any do).
        replace_root_one_in: A replacement at the root replaces the whole document one
            time in this many (1: always; None: never).

    Returns:
        A strategy of mutated documents (calling the function gives the strategy).
    """
    document = draw(documents)
    actions = ["replace"] * replace_weight + ["delete", "add"]
    for _ in range(draw(st.integers(1, 3))):
        paths = key_paths(document)
        if favoured is not None:
            chosen = [p for p in paths if favoured(document, p)]
            paths = chosen if chosen and draw(st.booleans()) else paths
        path = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(actions))
        if not path:
            if action == "replace" and _one_in(draw, replace_root_one_in):
                document = draw(hostile)
            continue
        parent = document
        try:
            for key in path[:-1]:
                parent = parent[key]
        except (KeyError, IndexError, TypeError):
            continue
        if not isinstance(parent, dict | list):
            continue
        if action == "replace":
            parent[path[-1]] = draw(hostile)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(extra_keys))] = draw(hostile)
        else:
            parent.append(draw(hostile))
    return document


def json_text(document: Any, big_text: Mapping[str, str]) -> str:
    """The document as JSON text, each placeholder string replaced by its big text.

    Args:
        document: The document (NaN and infinities are written as JSON's extensions).
        big_text: Placeholder strings and the text that stands for each.

    Returns:
        The text.
    """
    text = json.dumps(document)
    for key, big in big_text.items():
        text = text.replace(json.dumps(key), big)
    return text


def toml_number(value: bool | int | float) -> str:
    """A bool or number as TOML writes it (floats: nan, inf and -inf included).

    Args:
        value: The value.

    Returns:
        Its TOML text.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    return str(value)


def assert_one_line(message: str, *, start: str = "", shorter_than: int | None = None) -> None:
    """Checks a refusal's message: one line, no traceback, and no value echoed whole.

    Args:
        message: The message.
        start: What the message must begin with (the file's path, say).
        shorter_than: The message's length must be under this, where given.
    """
    assert message and "\n" not in message and "Traceback" not in message, message
    assert message.startswith(start), message
    if shorter_than is not None:
        assert len(message) < shorter_than, message
