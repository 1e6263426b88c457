"""Command line: ``python -m backend {serve,migrate,export-openapi}``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from backend import accounts_cli

OPENAPI_PATH = Path(__file__).resolve().parent.parent / "openapi" / "openapi.json"


def openapi_text() -> str:
    from backend.main import create_app

    return json.dumps(create_app().openapi(), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    from backend.db.session import DataDirError

    try:
        return _main(argv)
    except DataDirError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m backend")
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="migrate, then run the API and one worker")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=int, default=8000)
    sub.add_parser("migrate", help="upgrade the database to the latest schema")
    export = sub.add_parser("export-openapi", help="write openapi/openapi.json")
    export.add_argument("--output", type=Path, default=OPENAPI_PATH)
    accounts_cli.add_parsers(sub)
    args = parser.parse_args(argv)

    if args.command in ("users", "tokens"):
        return accounts_cli.run(args)
    if args.command == "serve":
        from backend.launcher import serve as run_serve

        return run_serve(args.host, args.port)
    if args.command == "migrate":
        from backend.db.migrate import upgrade
        from backend.settings import get_settings

        upgrade(get_settings().sqlalchemy_url)
        return 0
    if args.command == "export-openapi":
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(openapi_text())
        print(f"wrote {args.output}")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
