"""Bearer secrets: made with ``secrets``, stored as SHA-256, resolved to their user.

A secret looks like ``stp_<43 url-safe chars>`` (personal) or ``sts_...`` (session); the
prefix makes leaked tokens recognisable to secret scanners. Lookup is by hash, so no
stored secret is ever compared character by character.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from datetime import datetime, timedelta

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.db.tables import ApiToken, User, utcnow

PREFIXES = {"personal": "stp_", "session": "sts_"}


def _sha256(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def issue(session: Session, user: User, *, kind: str, name: str = "",
          ttl: timedelta | None = None) -> tuple[str, ApiToken]:
    """Make a token for ``user``; return the secret (shown once) and its stored row."""
    secret = PREFIXES[kind] + secrets.token_urlsafe(32)
    row = ApiToken(user_id=user.id, kind=kind, name=name, prefix=secret[:12],
                   secret_sha256=_sha256(secret),
                   expires_at=utcnow() + ttl if ttl is not None else None)
    session.add(row)
    session.commit()
    return secret, row


def resolve(session: Session, secret: str, *, now: datetime | None = None
            ) -> tuple[User, ApiToken] | None:
    """The active user and token behind ``secret``, or None (unknown, revoked, expired)."""
    if not secret.startswith(tuple(PREFIXES.values())) or len(secret) > 100:
        return None
    digest = _sha256(secret)
    found = session.execute(
        select(User, ApiToken).join(ApiToken, ApiToken.user_id == User.id)
        .where(ApiToken.secret_sha256 == digest)
    ).first()
    if found is None:
        return None
    user, token = found
    now = now or utcnow()
    if (not hmac.compare_digest(token.secret_sha256, digest) or token.revoked_at is not None
            or (token.expires_at is not None and token.expires_at <= now) or not user.is_active):
        return None
    return user, token


def touch(session: Session, token: ApiToken, *, every: timedelta = timedelta(minutes=1)) -> None:
    """Record use, at most once a minute, so reads do not turn into a write per request."""
    now = utcnow()
    if token.last_used_at is None or now - token.last_used_at > every:
        token.last_used_at = now
        session.commit()


def revoke(session: Session, token: ApiToken) -> None:
    if token.revoked_at is None:
        token.revoked_at = utcnow()
        session.commit()
