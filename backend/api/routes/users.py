"""User management, for admins."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, status
from sqlalchemy import select

from backend.api.deps import AdminUser, SessionDep
from backend.api.schemas.accounts import UserCreate, UserOut, UserUpdate
from backend.api.schemas.common import ResourceId
from backend.auth.users import create_user as create_user_record
from backend.db.tables import User

router = APIRouter(prefix="/users", tags=["users"])

LIMIT_FIELDS = {"max_active_runs", "max_active_run_hours", "max_active_jobs"}


@router.get("", response_model=list[UserOut], operation_id="list_users")
def list_users(_admin: AdminUser, session: SessionDep) -> list[UserOut]:
    return [UserOut.model_validate(u) for u in session.scalars(select(User).order_by(User.id))]


@router.post("", status_code=status.HTTP_201_CREATED, response_model=UserOut,
             operation_id="create_user", responses={409: {"description": "E-mail taken"}})
def create_user(body: UserCreate, _admin: AdminUser, session: SessionDep) -> UserOut:
    try:
        user = create_user_record(session, email=body.email, password=body.password,
                                  role=body.role, full_name=body.full_name)
    except ValueError as exc:
        code = status.HTTP_409_CONFLICT if "already exists" in str(exc) else 422
        raise HTTPException(code, str(exc)) from None
    return UserOut.model_validate(user)


@router.patch("/{user_id}", response_model=UserOut, operation_id="update_user")
def update_user(user_id: ResourceId, body: UserUpdate, admin: AdminUser, session: SessionDep) -> UserOut:
    """Change a role, deactivate (a deactivated user's tokens stop working at once), or set
    the user's limits on queued and running work."""
    user = session.get(User, user_id)
    if user is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"user {user_id} not found")
    if user.id == admin.id and (body.role not in (None, "admin") or body.is_active is False):
        raise HTTPException(status.HTTP_409_CONFLICT, "admins cannot demote or deactivate "
                            "themselves; ask another admin")
    for field, value in body.model_dump(exclude_unset=True).items():
        if value is None and field not in LIMIT_FIELDS:
            continue  # null limits reset to the default; other fields keep their value
        setattr(user, field, value.value if hasattr(value, "value") else value)
    session.commit()
    return UserOut.model_validate(user)
