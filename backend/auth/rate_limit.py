"""Sign-in rate limiting, kept in the database so every API process sees the same count."""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import delete, func, or_, select
from sqlalchemy.orm import Session

from backend.db.models import LoginFailure, utcnow


def seconds_until_allowed(session: Session, *, email: str, client: str, max_failures: int,
                          window_s: int) -> int:
    """0 when a sign-in may be tried; else how long until the oldest counted failure expires.

    Failures count per e-mail and per client address, so neither one account nor one client
    can be used to guess passwords quickly.
    """
    since = utcnow() - timedelta(seconds=window_s)
    for column, value in ((LoginFailure.email, email), (LoginFailure.client, client)):
        count, oldest = session.execute(
            select(func.count(), func.min(LoginFailure.at))
            .where(column == value, LoginFailure.at > since)
        ).one()
        if count >= max_failures and oldest is not None:
            if oldest.tzinfo is None:
                oldest = oldest.replace(tzinfo=since.tzinfo)
            return max(1, int((oldest - since).total_seconds()) + 1)
    return 0


def record_failure(session: Session, *, email: str, client: str, window_s: int) -> None:
    session.add(LoginFailure(email=email, client=client))
    # Keep the table small: anything older than the window no longer counts.
    session.execute(delete(LoginFailure).where(
        LoginFailure.at < utcnow() - timedelta(seconds=window_s)))
    session.commit()


def clear(session: Session, *, email: str, client: str) -> None:
    session.execute(delete(LoginFailure).where(
        or_(LoginFailure.email == email, LoginFailure.client == client)))
    session.commit()
