"""The operator console's command lines: `run … --progress / --console [HOST:]PORT`, `missionbot
status [--db F] [--json]` and `missionbot console --db F` (the journal alone, read-only)."""
from __future__ import annotations

import contextlib
import json
import logging
import queue
import secrets
import sys
import time
from pathlib import Path

from missionbot.console.live import LiveFile
from missionbot.console.status import status_of, status_text

logger = logging.getLogger(__name__)

DEFAULT_CONSOLE = "127.0.0.1:8080"


def add_run_options(run) -> None:
    run.add_argument("--progress", action="store_true",
                     help="live status in the terminal on a lockstep run too (always on real-time and hardware runs)")
    run.add_argument("--no-progress", action="store_true", help="no live status in the terminal")
    run.add_argument("--console", nargs="?", const=DEFAULT_CONSOLE, default=None, metavar="[HOST:]PORT",
                     help=f"serve the web console (default {DEFAULT_CONSOLE}; another address needs its token)")
    run.add_argument("--console-control", action="store_true",
                     help="a viewer with the token may act (pause, resume, acknowledge, accept GPS, abort)")
    run.add_argument("--console-token-file", default=None, help="read the console's token from this file")


def add_parsers(sub) -> None:
    status = sub.add_parser("status", help="a running or finished mission, from the journal and its live summary")
    status.add_argument("--db", default="runs/missionbot.db")
    status.add_argument("--run", type=int, default=None, help="this run (default: the latest)")
    status.add_argument("--json", action="store_true")
    console = sub.add_parser("console", help="the web console of a journal, read-only")
    console.add_argument("--db", default="runs/missionbot.db")
    console.add_argument("--listen", default=DEFAULT_CONSOLE, metavar="[HOST:]PORT")
    console.add_argument("--console-token-file", default=None)


def parse_listen(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--console {text!r}: expected [HOST:]PORT") from None
    if not 0 < number < 65536:
        raise ValueError(f"--console {text!r}: port out of range")
    return host or "127.0.0.1", number


def console_token(host: str, token_file: str | None) -> str | None:
    """No token on loopback; elsewhere the file's, or a new one (printed at start)."""
    if token_file:
        token = Path(token_file).read_text().strip()
        if not token:
            raise ValueError(f"{token_file}: the console token file is empty")
        return token
    if host in ("127.0.0.1", "localhost", "::1"):
        return None
    return secrets.token_urlsafe(16)


@contextlib.contextmanager
def attached(args, opts):
    """Around run_mission: the snapshot bus, the terminal status, the live file, the web console."""
    from missionbot.snapshot import SnapshotBus

    realtime_or_hw = opts.realtime or (opts.can_spec not in (None, "sim")) or getattr(args, "hw", None)
    want_terminal = not args.no_progress and (args.progress or realtime_or_hw)
    if not (want_terminal or args.console):
        yield
        return
    listen = parse_listen(args.console) if args.console else None
    token = console_token(listen[0], args.console_token_file) if listen else None
    bus = opts.snapshots = SnapshotBus()
    started = []
    try:
        started.append(LiveFile(bus, Path(opts.db).parent).start())
        if want_terminal:
            from missionbot.console.terminal import TerminalStatus

            started.append(TerminalStatus(bus).start())
        if listen:
            try:
                import nicegui  # noqa: F401  (imported by the console's own process)
            except ImportError as exc:
                raise ValueError(f"the web console needs NiceGUI: pip install -e '.[console]' ({exc})") from None
            from missionbot.console.web_process import WebConsoleProcess

            opts.operator_inputs = queue.SimpleQueue()
            web = WebConsoleProcess(bus, listen[0], listen[1], token=token, control=args.console_control,
                             inputs=opts.operator_inputs)
            started.append(web.start())
            print(f"console: {web.url}" + (f"  token {token}" if token and not args.console_token_file else ""),
                  file=sys.stderr, flush=True)
        yield
        if listen:
            web.drain()  # the open pages get the run's last snapshot (its outcome) before the console stops
    finally:
        for part in reversed(started):
            part.stop()


# -- missionbot status ------------------------------------------------------------------------------
def status(args) -> int:
    if not Path(args.db).exists():
        print(f"{args.db}: no journal yet (run a mission first)", file=sys.stderr)
        return 2
    try:
        facts = status_of(args.db, args.run)
    except LookupError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    if args.json:
        facts = {k: v for k, v in facts.items() if k != "summary"} | {
            "outcome": (facts["summary"] or {}).get("outcome")}
        print(json.dumps(facts, default=str))
        return 0
    print(status_text(facts))
    return 0


def console(args) -> int:
    """The web console of a journal: its latest run, re-read every second; nothing can be pressed."""
    from missionbot.console.web import JournalFeed, WebConsole

    if not Path(args.db).exists():
        print(f"{args.db}: no journal yet (run a mission first)", file=sys.stderr)
        return 2
    host, port = parse_listen(args.listen)
    token = console_token(host, args.console_token_file)
    feed = JournalFeed(args.db)
    web = WebConsole(feed.bus, host, port, token=token, control=False, inputs=None)
    feed.start()
    web.start()
    print(f"console: {web.url}" + (f"  token {token}" if token and not args.console_token_file else ""),
          file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        web.stop()
        feed.stop()
    return 0
