"""Request dependencies as ``Annotated`` types: database session, settings, signed-in user.

A request is signed in by ``Authorization: Bearer <token>`` (personal API tokens, for
scripts) or by the browser's session cookie. Both resolve to a token row checked on every
request, so revocation and deactivation take effect at once.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, status
from fastapi.security import APIKeyCookie, HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from backend.auth import tokens
from backend.db.session import get_session
from backend.db.tables import ApiToken, Role, User
from backend.settings import Settings, get_settings

SESSION_COOKIE = "slimtube_session"

async def _settings() -> Settings:
    # async: a cached value needs no trip through the thread pool
    return get_settings()


SessionDep = Annotated[Session, Depends(get_session)]
SettingsDep = Annotated[Settings, Depends(_settings)]

bearer_scheme = HTTPBearer(
    auto_error=False, scheme_name="PersonalToken",
    description="Personal API token (`stp_...`) from POST /api/v1/tokens")
cookie_scheme = APIKeyCookie(
    name=SESSION_COOKIE, auto_error=False, scheme_name="BrowserSession",
    description="Session cookie set by POST /api/v1/auth/login")


def _unauthorized(message: str) -> HTTPException:
    return HTTPException(status.HTTP_401_UNAUTHORIZED, message,
                         headers={"WWW-Authenticate": "Bearer"})


@dataclass(frozen=True)
class SignedIn:
    """Who is calling and with which credential (a browser session or a personal token)."""

    user: User
    token: ApiToken


def get_signed_in(
    session: SessionDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)],
    cookie_secret: Annotated[str | None, Depends(cookie_scheme)],
) -> SignedIn:
    secret = credentials.credentials if credentials is not None else cookie_secret
    if not secret:
        raise _unauthorized("not signed in: send a bearer token or sign in")
    found = tokens.resolve(session, secret)
    if found is None:
        raise _unauthorized("the token or session is invalid, expired or revoked")
    user, token = found
    tokens.touch(session, token)
    return SignedIn(user, token)


SignedInDep = Annotated[SignedIn, Depends(get_signed_in)]


async def get_current_user(signed_in: SignedInDep) -> User:
    return signed_in.user


CurrentUser = Annotated[User, Depends(get_current_user)]


def require_role(minimum: Role) -> Callable[[User], Awaitable[User]]:
    async def check(user: CurrentUser) -> User:
        if Role(user.role).rank < minimum.rank:
            raise HTTPException(status.HTTP_403_FORBIDDEN,
                                f"this needs the {minimum.value} role; you are {user.role}")
        return user

    return check


StaffUser = Annotated[User, Depends(require_role(Role.staff))]
AdminUser = Annotated[User, Depends(require_role(Role.admin))]


def may_manage(user: User, owner_id: int | None) -> bool:
    """Staff act on their own work; admins on anyone's."""
    return user.role == Role.admin.value or (owner_id is not None and owner_id == user.id)
