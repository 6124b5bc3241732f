"""The operator console's command lines: `run … --progress / --console [HOST:]PORT`, `missionbot
status [--db F] [--json]` and `missionbot console --db F` (the journal alone, read-only)."""
from __future__ import annotations

import contextlib
import json
import logging
import queue
import secrets
import sys
import threading
import time
from pathlib import Path

logger = logging.getLogger(__name__)

DEFAULT_CONSOLE = "127.0.0.1:8080"
LIVE_EVERY_S = 1.0
LIVE_STALE_S = 5.0  # a live file older than this belongs to a run that is no longer heard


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


class LiveFile:
    """The latest snapshot as JSON beside the recording (runs/<mission>-<run>.live.json), once a
    second, from its own thread: what `missionbot status` reads of a running mission."""

    def __init__(self, bus, directory: Path):
        self.bus, self.directory = bus, directory
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="live-summary", daemon=True)
        self._written = -1

    def start(self) -> "LiveFile":
        self._thread.start()
        return self

    def _loop(self) -> None:
        while not self._stop.wait(LIVE_EVERY_S):
            self.write()

    def write(self) -> None:
        s = self.bus.latest
        if s is None or s.seq == self._written:
            return
        self._written = s.seq
        path = live_path(self.directory, s.mission, s.run_id)
        part = path.with_suffix(".part")
        try:
            part.write_text(json.dumps(s.as_json()) + "\n")
            part.replace(path)
        except OSError as exc:
            logger.warning("%s: %s", path, exc)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.write()


def live_path(directory: Path, mission: str, run_id: int) -> Path:
    return Path(directory) / f"{mission}-{run_id}.live.json"


@contextlib.contextmanager
def attached(args, opts):
    """Around run_mission: the snapshot bus, the terminal status, the live file, the web console."""
    from .snapshot import SnapshotBus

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
            from .console.terminal import TerminalStatus

            started.append(TerminalStatus(bus).start())
        if listen:
            try:
                import nicegui  # noqa: F401  (imported by the console's own process)
            except ImportError as exc:
                raise ValueError(f"the web console needs NiceGUI: pip install -e '.[console]' ({exc})") from None
            from .console.web_process import WebConsoleProcess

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
def status_of(db: str, run: int | None = None) -> dict:
    """The facts of a run: the journal's record, its progress, its plots, and the live snapshot."""
    import sqlite3

    uri = f"file:{Path(db).resolve()}?mode=ro"
    con = sqlite3.connect(uri, uri=True)
    con.row_factory = sqlite3.Row
    try:
        row = con.execute("SELECT * FROM runs WHERE id = ?", (run,)).fetchone() if run is not None else \
            con.execute("SELECT * FROM runs ORDER BY id DESC LIMIT 1").fetchone()
        if row is None:
            raise LookupError(f"{db}: no run {run}" if run is not None else f"{db}: no run yet")
        info = dict(row)
        progress = con.execute("SELECT * FROM progress WHERE mission = ?", (info["mission"],)).fetchone()
        chain, rid = [], info["id"]
        while rid is not None and rid not in chain:
            chain.append(rid)
            parent = con.execute("SELECT resumed_from FROM runs WHERE id = ?", (rid,)).fetchone()
            rid = parent[0] if parent else None
        marks = ",".join("?" * len(chain))
        plots = [dict(r) for r in con.execute(
            f"SELECT waypoint_id, status, flux, flux_se, flux_method, flags, run_id, end_utc, x, y "
            f"FROM measurements WHERE run_id IN ({marks}) ORDER BY id", chain)]
        actions = [dict(r) for r in con.execute("SELECT t, utc, source, action FROM operator_actions "
                                                "WHERE run_id = ? ORDER BY t", (info["id"],))] \
            if con.execute("SELECT 1 FROM sqlite_master WHERE name = 'operator_actions'").fetchone() else []
    finally:
        con.close()
    directory = Path(db).parent
    summary_file = directory / f"{info['mission']}-{info['id']}.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
    live_file = live_path(directory, info["mission"], info["id"])
    live = json.loads(live_file.read_text()) if live_file.exists() else None
    age = time.time() - live["wall_utc"] if live else None
    if info["outcome"] is not None:
        state = info["outcome"]
    elif live is not None and age is not None and age <= LIVE_STALE_S:
        state = "running"
    else:
        state = "not heard from (killed, or stopped without an end)" if live is not None else \
            "unfinished (no live summary tells whether it still runs)"
    return {"run": info, "state": state, "progress": dict(progress) if progress else None, "plots": plots,
            "live": live, "live_age_s": None if age is None else round(age, 1), "summary": summary,
            "operator_actions": actions}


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


def status_text(facts: dict) -> str:
    from .console import format as fmt
    from .console.snapshot_json import snapshot_from_json

    run, lines = facts["run"], []
    lines.append(f"run {run['id']} of {run['mission']} ({run['source']}), started {run['started_utc']}: "
                 f"{facts['state']}" + (f", ended {run['ended_utc']}" if run["ended_utc"] else ""))
    live = snapshot_from_json(facts["live"]) if facts["live"] else None
    if live is not None:
        lines.append(f"  as of {facts['live_age_s']:.0f} s ago (t = {live.t_s:.1f} s):")
        lines.append("  " + fmt.where_line(live))
        if live.closure is not None:
            lines.append("  " + fmt.closure_line(live.closure))
        lines.append("  " + fmt.localisation_line(live))
        lines.append("  " + fmt.drive_line(live))
        lines += ["  " + fmt.hold_line(h, live.t_s) for h in live.holds]
        lines += ["  " + fmt.fault_line(f) for f in live.faults]
    elif facts["progress"]:
        p = facts["progress"]
        lines.append(f"  journal: waypoint {p['waypoint_index'] + 1} {p['waypoint_id']} phase {p['phase']}, "
                     f"chamber {p['chamber']} (updated {p['updated_utc']})")
    summary = facts["summary"]
    if summary and live is None:
        for f in summary.get("faults", []):
            lines.append(f"  FAULT t={f['t_s']:.1f} s {f['source']}: {f['kind']}: {f['text']}")
    lines.append("")
    lines.append(f"  {'plot':12s} {'status':11s} {'flux':>9s} {'± se':>7s} {'method':14s} flags")
    for p in facts["plots"]:
        lines.append(f"  {p['waypoint_id'][:12]:12s} {p['status']:11s} {fmt.number(p['flux'], '9.2f'):>9s} "
                     f"{fmt.number(p['flux_se'], '7.2f'):>7s} {(p['flux_method'] or ''):14s} {p['flags'] or ''}")
    if not facts["plots"]:
        lines.append("  (no measurement yet)")
    for a in facts["operator_actions"]:
        lines.append(f"  operator: {a['action']} from {a['source']} at t = {a['t']:.1f} s")
    return "\n".join(lines)


def console(args) -> int:
    """The web console of a journal: its latest run, re-read every second; nothing can be pressed."""
    from .console.web import JournalFeed, WebConsole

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
