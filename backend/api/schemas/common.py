"""Shapes shared by several resources."""

from __future__ import annotations

import re
from datetime import date
from typing import Annotated, Any, Generic, TypeVar

from fastapi import Path
from pydantic import BaseModel, BeforeValidator

T = TypeVar("T")


class Page(BaseModel, Generic[T]):
    items: list[T]
    total: int
    limit: int
    offset: int


class ErrorBody(BaseModel):
    detail: object


def _iso_date_only(value: Any) -> Any:
    """Accept ``YYYY-MM-DD`` strings (and dates), not pydantic's lax numbers-as-timestamps."""
    if isinstance(value, date):
        return value
    if isinstance(value, str) and re.fullmatch(r"\d{4}-\d{2}-\d{2}", value):
        return value
    raise ValueError("expected a date as YYYY-MM-DD")


IsoDate = Annotated[date, BeforeValidator(_iso_date_only)]


#: Database ids are 32-bit; a larger number is a 422, not a database overflow.
MAX_ID = 2_147_483_647
ResourceId = Annotated[int, Path(ge=1, le=MAX_ID)]
