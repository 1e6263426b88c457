"""Personal API tokens for scripts: made (secret shown once), listed, revoked."""

from __future__ import annotations

from datetime import timedelta

from fastapi import APIRouter, HTTPException, Response, status
from sqlalchemy import select

from backend.api.deps import CurrentUser, SessionDep, SettingsDep, SignedInDep, may_manage
from backend.api.schemas.accounts import TokenCreate, TokenCreated, TokenOut
from backend.api.schemas.common import ResourceId
from backend.auth import tokens
from backend.db.tables import ApiToken

router = APIRouter(prefix="/tokens", tags=["tokens"])


@router.post("", status_code=status.HTTP_201_CREATED, response_model=TokenCreated,
             operation_id="create_token",
             responses={403: {"description": "Called with a personal token, not a session"}})
def create_token(body: TokenCreate, signed_in: SignedInDep, session: SessionDep,
                 settings: SettingsDep) -> TokenCreated:
    """Make a personal token with the caller's own rights; its secret is in this answer only.

    Only a signed-in browser session may make one (or ``python -m backend tokens create``): a
    token made with another token would outlive that token's revocation."""
    if signed_in.token.kind != "session":
        raise HTTPException(status.HTTP_403_FORBIDDEN, "personal tokens are made from a "
                            "signed-in browser session (or the tokens create command), not "
                            "with another personal token")
    user = signed_in.user
    days = min(body.expires_in_days, settings.personal_token_max_days)
    secret, row = tokens.issue(session, user, kind="personal", name=body.name,
                               ttl=timedelta(days=days))
    return TokenCreated(**TokenOut.model_validate(row).model_dump(), token=secret)


@router.get("", response_model=list[TokenOut], operation_id="list_tokens")
def list_tokens(user: CurrentUser, session: SessionDep) -> list[TokenOut]:
    rows = session.scalars(select(ApiToken).where(ApiToken.user_id == user.id,
                                                  ApiToken.kind == "personal")
                           .order_by(ApiToken.id)).all()
    return [TokenOut.model_validate(r) for r in rows]


@router.delete("/{token_id}", status_code=status.HTTP_204_NO_CONTENT,
               operation_id="revoke_token")
def revoke_token(token_id: ResourceId, user: CurrentUser, session: SessionDep) -> Response:
    """Revoke a token at once (admins may revoke anyone's)."""
    row = session.get(ApiToken, token_id)
    if row is None or not may_manage(user, row.user_id):
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"token {token_id} not found")
    tokens.revoke(session, row)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
