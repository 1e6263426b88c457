"""Sign-in rate limiting, kept in the database so every API process sees the same count.

Failures are counted two ways, independently, over a sliding window:

* per account (the e-mail, from any address): ``LOGIN_MAX_FAILURES`` locks that account's
  sign-in for the rest of the window, so one password cannot be guessed quickly;
* per client address (any e-mail): ``LOGIN_MAX_FAILURES_PER_ADDRESS``, larger, locks sign-in
  from that address, so one machine cannot spray guesses over many accounts. A browser that
  has signed in to the account before (a known-device cookie, :mod:`backend.auth.devices`)
  is let through an address lock-out, so a lab behind one NAT address is not locked out by
  one person's (or one intruder's) failures.

A success clears only its own account's failures.
"""

from __future__ import annotations

from datetime import datetime, timedelta

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from backend.db.tables import LoginFailure, utcnow


def _wait(session: Session, column, value: str, max_failures: int, window_s: int) -> int:  # noqa: ANN001
    since = utcnow() - timedelta(seconds=window_s)
    count, oldest = session.execute(
        select(func.count(), func.min(LoginFailure.at))
        .where(column == value, LoginFailure.at > since)).one()
    if count < max_failures or oldest is None:
        return 0
    oldest = _aware(oldest, since)
    return max(1, int((oldest - since).total_seconds()) + 1)


def _aware(moment: datetime, like: datetime) -> datetime:
    return moment.replace(tzinfo=like.tzinfo) if moment.tzinfo is None else moment


def account_wait(session: Session, email: str, *, max_failures: int, window_s: int) -> int:
    """0 when the account may be tried; else seconds until its oldest counted failure expires."""
    return _wait(session, LoginFailure.email, email, max_failures, window_s)


def address_wait(session: Session, client: str, *, max_failures: int, window_s: int) -> int:
    """0 when sign-in from ``client`` may be tried; else seconds until it may."""
    return _wait(session, LoginFailure.client, client, max_failures, window_s)


def record_failure(session: Session, *, email: str, client: str, window_s: int) -> None:
    session.add(LoginFailure(email=email, client=client[:64]))
    # Keep the table small: anything older than the window no longer counts.
    session.execute(delete(LoginFailure).where(
        LoginFailure.at < utcnow() - timedelta(seconds=window_s)))
    session.commit()


def clear_account(session: Session, email: str) -> None:
    """Forget the failures against one account (after its correct password)."""
    session.execute(delete(LoginFailure).where(LoginFailure.email == email))
    session.commit()
