"""Text fields without control characters, alike on SQLite and PostgreSQL.

PostgreSQL refuses NUL in text (a 500 deep in the driver) while SQLite stores it; other
control characters make names that print wrongly or hide what they say. Request fields are
therefore checked at the schema: a name (``Line``) may hold no control character at all,
free text (``Text``) only tab, line feed and carriage return.
"""

from __future__ import annotations

import re
from typing import Annotated, Any

from pydantic import AfterValidator

#: C0 controls, DEL and C1 controls.
_ANY_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f]")
#: The same less tab, line feed and carriage return.
_CONTROL_IN_TEXT = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def control_character_problem(value: str, *, multiline: bool = False) -> str | None:
    """Why ``value`` is refused (which character, where), or None when it is acceptable."""
    found = (_CONTROL_IN_TEXT if multiline else _ANY_CONTROL).search(value)
    if found is None:
        return None
    allowed = "text without control characters other than tab and line breaks" if multiline \
        else "text without control characters (no NUL, tab or line break)"
    return (f"control character U+{ord(found.group()):04X} at position {found.start()}; "
            f"expected {allowed}")


def _line(value: str) -> str:
    problem = control_character_problem(value)
    if problem:
        raise ValueError(problem)
    return value


def _text(value: str) -> str:
    problem = control_character_problem(value, multiline=True)
    if problem:
        raise ValueError(problem)
    return value


#: A one-line name, label, e-mail or filter: no control characters.
Line = Annotated[str, AfterValidator(_line)]
#: Free text such as notes: tab and line breaks allowed, no other control characters.
Text = Annotated[str, AfterValidator(_text)]


def first_control_character(value: Any, path: str = "") -> tuple[str, str] | None:
    """The first string (key or value) in a JSON-like value holding a control character:
    ``(dotted path, problem)``, or None. Used for JSON carried inside form fields."""
    if isinstance(value, str):
        problem = control_character_problem(value, multiline=True)
        return (path, problem) if problem else None
    if isinstance(value, dict):
        for key, item in value.items():
            where = f"{path}.{key}" if path else str(key)
            problem = control_character_problem(str(key))
            if problem:
                return (path or "(key)", f"key {key!r}: {problem}")
            found = first_control_character(item, where)
            if found:
                return found
    if isinstance(value, list):
        for k, item in enumerate(value):
            found = first_control_character(item, f"{path}[{k}]")
            if found:
                return found
    return None
