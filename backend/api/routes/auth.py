"""Browser sign-in and sign-out (session cookie), and who am I."""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

from fastapi import APIRouter, Cookie, HTTPException, Request, Response, status

from backend.api.deps import SESSION_COOKIE, CurrentUser, SessionDep, SettingsDep
from backend.api.schemas.accounts import LoginRequest, SessionOut, UserOut
from backend.auth import devices, rate_limit, tokens
from backend.auth.passwords import verify_password
from backend.auth.users import find_by_email

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post("/login", response_model=SessionOut, operation_id="login",
             responses={401: {"description": "Wrong e-mail or password"},
                        429: {"description": "Too many failed sign-ins; see Retry-After"}})
def login(body: LoginRequest, request: Request, response: Response, session: SessionDep,
          settings: SettingsDep,
          slimtube_device: Annotated[str | None, Cookie(include_in_schema=False)] = None
          ) -> SessionOut:
    """Check the password and set an HttpOnly session cookie (and a known-device cookie)."""
    email = body.email.strip().lower()
    client = request.client.host if request.client else "unknown"
    user = find_by_email(session, email)
    wait = rate_limit.account_wait(session, email, max_failures=settings.login_max_failures,
                                   window_s=settings.login_window_s)
    if wait:
        raise _too_many(f"too many failed sign-ins to this account; try again in {wait} s", wait)
    wait = rate_limit.address_wait(session, client,
                                   max_failures=settings.login_max_failures_per_address,
                                   window_s=settings.login_window_s)
    if wait and not devices.vouches_for(slimtube_device, user):
        raise _too_many(f"too many failed sign-ins from this address; try again in {wait} s "
                        "(a browser that has signed in to this account before may still sign "
                        "in)", wait)
    if not verify_password(user.password_hash if user else None, body.password) or (
            user is not None and not user.is_active):
        rate_limit.record_failure(session, email=email, client=client,
                                  window_s=settings.login_window_s)
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "e-mail or password is wrong")
    rate_limit.clear_account(session, email)
    secret, token = tokens.issue(session, user, kind="session", name="browser",
                                 ttl=timedelta(seconds=settings.session_ttl_s))
    response.set_cookie(SESSION_COOKIE, secret, max_age=settings.session_ttl_s, httponly=True,
                        secure=settings.session_cookie_secure, samesite="strict", path="/")
    device_ttl = settings.login_device_ttl_days * 86400
    response.set_cookie(devices.DEVICE_COOKIE, devices.issue(user, device_ttl),
                        max_age=device_ttl, httponly=True, secure=settings.session_cookie_secure,
                        samesite="strict", path="/api/v1/auth/login")
    return SessionOut(user=UserOut.model_validate(user), expires_at=token.expires_at)


def _too_many(message: str, wait: int) -> HTTPException:
    return HTTPException(status.HTTP_429_TOO_MANY_REQUESTS, message,
                         headers={"Retry-After": str(wait)})


@router.post("/logout", status_code=status.HTTP_204_NO_CONTENT, operation_id="logout")
def logout(session: SessionDep, settings: SettingsDep,
           slimtube_session: Annotated[str | None, Cookie(include_in_schema=False)] = None
           ) -> Response:
    """End the browser session (its token is revoked, not only forgotten by the browser)."""
    if slimtube_session:
        found = tokens.resolve(session, slimtube_session)
        if found is not None and found[1].kind == "session":
            tokens.revoke(session, found[1])
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    response.delete_cookie(SESSION_COOKIE, path="/", secure=settings.session_cookie_secure,
                           httponly=True, samesite="strict")
    return response


@router.get("/me", response_model=UserOut, operation_id="get_current_user")
def me(user: CurrentUser) -> UserOut:
    return UserOut.model_validate(user)
