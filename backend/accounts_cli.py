"""``python -m backend users ...`` and ``python -m backend tokens ...``: accounts from a shell.

The first admin is made here (there is no default account or password). Passwords are read
from the terminal without echo, or from standard input with ``--password-stdin``.
"""

from __future__ import annotations

import argparse
import getpass
import sys
from datetime import timedelta

from sqlalchemy import select

from backend.db.tables import Role, User


def add_parsers(sub: argparse._SubParsersAction) -> None:
    users = sub.add_parser("users", help="create and manage user accounts")
    users_sub = users.add_subparsers(dest="action", required=True)
    create = users_sub.add_parser("create", help="create a user (e.g. the first admin)")
    create.add_argument("--email", required=True)
    create.add_argument("--role", choices=[r.value for r in Role], default=Role.viewer.value)
    create.add_argument("--name", default="")
    create.add_argument("--password-stdin", action="store_true",
                        help="read the password from standard input instead of a prompt")
    users_sub.add_parser("list", help="list users")
    set_role = users_sub.add_parser("set-role", help="change a user's role")
    set_role.add_argument("--email", required=True)
    set_role.add_argument("--role", choices=[r.value for r in Role], required=True)
    deactivate = users_sub.add_parser("deactivate", help="block a user's sign-in and tokens")
    deactivate.add_argument("--email", required=True)

    tokens = sub.add_parser("tokens", help="personal API tokens")
    tokens_sub = tokens.add_subparsers(dest="action", required=True)
    make = tokens_sub.add_parser("create", help="make a token for a user and print its secret")
    make.add_argument("--email", required=True)
    make.add_argument("--name", required=True)
    make.add_argument("--days", type=int, default=90)


def _read_password(from_stdin: bool) -> str:
    if from_stdin:
        return sys.stdin.readline().rstrip("\n")
    first = getpass.getpass("Password: ")
    if getpass.getpass("Repeat password: ") != first:
        raise ValueError("password: the two entries differ")
    return first


def run(args: argparse.Namespace) -> int:
    from backend.auth import tokens
    from backend.auth.users import create_user, find_by_email
    from backend.db.migrate import upgrade
    from backend.db.session import session_factory
    from backend.settings import get_settings

    settings = get_settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    upgrade(settings.sqlalchemy_url)
    with session_factory(settings)() as session:
        try:
            if args.command == "users" and args.action == "create":
                user = create_user(session, email=args.email, role=args.role,
                                   full_name=args.name,
                                   password=_read_password(args.password_stdin))
                print(f"created {user.role} {user.email} (id {user.id})")
            elif args.command == "users" and args.action == "list":
                for user in session.scalars(select(User).order_by(User.id)):
                    state = "active" if user.is_active else "inactive"
                    print(f"{user.id}\t{user.email}\t{user.role}\t{state}")
            elif args.command == "tokens" and args.action == "create":
                user = _existing(session, find_by_email, args.email)
                secret, _row = tokens.issue(session, user, kind="personal", name=args.name,
                                            ttl=timedelta(days=args.days))
                print(secret)
            else:
                user = _existing(session, find_by_email, args.email)
                if args.action == "set-role":
                    user.role = Role(args.role).value
                else:
                    user.is_active = False
                session.commit()
                print(f"{user.email}: role {user.role}, {'active' if user.is_active else 'inactive'}")
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    return 0


def _existing(session, find_by_email, email: str) -> User:  # noqa: ANN001
    user = find_by_email(session, email)
    if user is None:
        raise ValueError(f"email: no user with e-mail {email}")
    return user
