"""User records: create, find by e-mail, change role or activity."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.auth.passwords import hash_password
from backend.db.tables import Role, User
from backend.specs.text import control_character_problem


def normalise_email(email: str) -> str:
    email = email.strip().lower()
    problem = control_character_problem(email)
    if problem:
        raise ValueError(f"email: {problem}")
    if "@" not in email or len(email) > 320 or email.startswith("@") or email.endswith("@"):
        raise ValueError(f"email: {email!r} is not an e-mail address")
    return email


def find_by_email(session: Session, email: str) -> User | None:
    return session.scalar(select(User).where(User.email == email.strip().lower()))


def create_user(session: Session, *, email: str, password: str, role: Role | str,
                full_name: str = "") -> User:
    email = normalise_email(email)
    role = Role(role)
    if find_by_email(session, email) is not None:
        raise ValueError(f"email: a user with e-mail {email} already exists")
    user = User(email=email, full_name=full_name, role=role.value,
                password_hash=hash_password(password))
    session.add(user)
    session.commit()
    return user
