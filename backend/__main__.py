"""Command line: ``python -m backend {serve,migrate,export-openapi,backup,restore,users,tokens}``."""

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
    from backend.backup import BackupError
    from backend.db.session import DataDirError

    try:
        return _main(argv)
    except (DataDirError, BackupError) as exc:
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
    backup = sub.add_parser("backup", help="consistent backup of the database and results "
                            "folder while the service runs")
    backup.add_argument("--output", type=Path, required=True, help="a new (or empty) folder")
    restore = sub.add_parser("restore", help="restore a backup into the configured (empty) "
                             "database and results folder")
    restore.add_argument("--from", dest="source", type=Path, help="the backup folder")
    restore.add_argument("--force", action="store_true",
                         help="replace a database that already holds data")
    restore.add_argument("--no-requeue", action="store_true",
                         help="do not publish the restored queued jobs")
    restore.add_argument("--requeue-only", action="store_true",
                         help="only publish the queued jobs again (broker was down)")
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
    if args.command in ("backup", "restore"):
        return _backup_command(args)
    if args.command == "export-openapi":
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(openapi_text())
        print(f"wrote {args.output}")
        return 0
    return 2


def _backup_command(args: argparse.Namespace) -> int:
    from backend import backup as backups
    from backend.settings import get_settings

    settings = get_settings()
    if args.command == "backup":
        manifest = backups.backup(settings, args.output)
        print(f"backed up {manifest.database} database (revision {manifest.revision}) and "
              f"results to {args.output.resolve()}: {json.dumps(manifest.counts)}")
        return 0
    if args.requeue_only:
        print(json.dumps(backups.requeue_only(settings)))
        return 0
    if args.source is None:
        print("error: restore needs --from DIR", file=sys.stderr)
        return 2
    report = backups.restore(settings, args.source, force=args.force,
                             requeue=not args.no_requeue)
    print(f"restored {args.source.resolve()}: {json.dumps(report)}")
    return 0 if "requeue_error" not in report else 1


if __name__ == "__main__":
    sys.exit(main())
