"""The web console (NiceGUI on FastAPI/uvicorn, in its own thread).

It reads only the latest Snapshot from the bus and acts only by putting (source, button) on the
executive's input queue — the pad's own buttons (b pause, a resume, start acknowledge, y accept
GPS) and abort — so the page can never send motion. The tick journals each action with its source.

Security: loopback by default. With a token (required off loopback), a request without it gets
an empty page and every action and API call is refused; acting needs ``control`` (--console-control)
as well. NiceGUI keeps one app per process: one WebConsole per process."""
from __future__ import annotations

import hmac
import json
import logging
import threading
import time

from fastapi import Request  # at module level: FastAPI resolves the handlers' annotations here

from missionbot.snapshot import SnapshotBus
from missionbot.console import format as fmt
from missionbot.console.field_svg import field_svg

logger = logging.getLogger(__name__)

UPDATE_EVERY_S = 0.25  # the page's refresh from the latest snapshot
BUTTONS = {"pause": "b", "resume": "a", "acknowledge": "start", "accept_gps": "y", "abort": "abort"}
_CURRENT: "WebConsole | None" = None
_REGISTERED = False


class WebConsole:
    def __init__(self, bus: SnapshotBus, host: str = "127.0.0.1", port: int = 8080, *, token: str | None = None,
                 control: bool = False, inputs=None):
        self.bus, self.host, self.port, self.token = bus, host, port, token
        self.control = control and inputs is not None
        self.inputs = inputs
        self.actions: list[tuple[float, str, str]] = []  # what this console put on the queue
        self.shown: dict[int, int] = {}  # each open page: the snapshot it shows last
        self._server = None
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/" + (f"?token={self.token}" if self.token else "")

    def authorised(self, token: str | None) -> bool:
        return self.token is None or (token is not None and hmac.compare_digest(str(token), self.token))

    def act(self, action: str, token: str | None, source: str) -> tuple[bool, str]:
        if not self.authorised(token):
            return False, "a valid token is required"
        if not self.control:
            return False, "this console is view-only (start it with --console-control)"
        if action not in BUTTONS:
            return False, f"unknown action {action!r} (one of {', '.join(BUTTONS)})"
        self.inputs.put((source, action, BUTTONS[action]))
        self.actions.append((time.time(), source, action))
        logger.info("console: %s from %s", action, source)
        return True, "sent"

    def start(self) -> "WebConsole":
        global _CURRENT
        import uvicorn
        from fastapi import FastAPI
        from nicegui import ui

        if _CURRENT is not None:
            raise RuntimeError("one web console per process")
        _CURRENT = self
        app = FastAPI()
        _register(app)
        own_lifespan = app.router.lifespan_context
        ui.run_with(app, title="missionbot console", show_welcome_message=False, binding_refresh_interval=None,
                    reconnect_timeout=10.0)
        config = uvicorn.Config(app, host=self.host, port=self.port, log_level="warning", lifespan="on",
                                ws="websockets-sansio" if _has_sansio() else "auto")
        self._server = uvicorn.Server(config)
        _direct_lifespan(app, own_lifespan, self._server)
        self._thread = threading.Thread(target=self._server.run, name="web-console", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + 20.0
        while not self._server.started and time.monotonic() < deadline and self._thread.is_alive():
            time.sleep(0.05)
        if not self._server.started:
            _CURRENT = None
            raise ValueError(f"the web console did not start on {self.host}:{self.port} (is the port in use?)")
        return self

    def drain(self, timeout: float = 5.0) -> None:
        """Until every open page shows the latest snapshot (a run's outcome), at most ``timeout``."""
        latest, end = self.bus.latest, time.monotonic() + timeout
        while latest is not None and time.monotonic() < end and any(v < latest.seq for v in list(self.shown.values())):
            time.sleep(0.05)
        if self.shown:
            time.sleep(0.3)  # NiceGUI's outbox sends the last updates

    def stop(self) -> None:
        global _CURRENT
        if self._server is not None:
            self._server.should_exit = True
            self._thread.join(timeout=5.0)
        _CURRENT = None


def _direct_lifespan(app, own_lifespan, server) -> None:
    """NiceGUI's run_with finds its uvicorn server by scanning every object the garbage collector
    tracks, and canopen's placeholder network raises on any attribute access (even __class__), so
    that scan fails whenever canopen is imported. The same start-up, told the server directly."""
    try:
        from contextlib import asynccontextmanager

        from nicegui.nicegui import _shutdown, _startup
        from nicegui.server import Server
    except ImportError:  # another NiceGUI: its own lifespan (and its scan) stays
        return

    @asynccontextmanager
    async def lifespan(inner):
        Server.instance = server
        await _startup()
        async with own_lifespan(inner) as state:
            yield state
        await _shutdown()

    app.router.lifespan_context = lifespan


def _has_sansio() -> bool:
    try:
        import uvicorn.protocols.websockets.websockets_sansio_impl  # noqa: F401
        return True
    except ImportError:
        return False


def _client(request) -> str:
    return f"web:{request.client.host if request.client else '?'}"


def _register(app) -> None:
    """The page and the JSON API, on a fresh FastAPI app (the page once per process)."""
    global _REGISTERED
    from fastapi.responses import JSONResponse
    from nicegui import ui

    @app.get("/api/snapshot")
    def api_snapshot(request: Request, token: str | None = None):
        console = _CURRENT
        if console is None or not console.authorised(token or request.headers.get("x-token")):
            return JSONResponse({"error": "a valid token is required"}, status_code=403)
        s = console.bus.latest
        return JSONResponse(None if s is None else json.loads(json.dumps(s.as_json(), default=str)))

    @app.post("/api/action/{action}")
    def api_action(action: str, request: Request, token: str | None = None):
        console = _CURRENT
        if console is None:
            return JSONResponse({"error": "no console"}, status_code=503)
        ok, text = console.act(action, token or request.headers.get("x-token"), _client(request).replace("web", "api"))
        return JSONResponse({"ok": ok, "text": text}, status_code=200 if ok else 403)

    if _REGISTERED:
        return
    _REGISTERED = True

    @ui.page("/")
    def page(request: Request, token: str | None = None):
        console = _CURRENT
        if console is None or not console.authorised(token):
            ui.label("missionbot console: a valid token is required (?token=…, printed at start)") \
                .props('data-testid="locked"')
            return
        build_page(console, token, _client(request))


def build_page(console: WebConsole, token: str | None, source: str) -> None:
    from nicegui import ui

    ui.label("missionbot").classes("text-h5")
    where = ui.label("waiting for the first tick…").props('data-testid="where"').classes("text-subtitle1")
    with ui.row().classes("w-full"):
        loc = ui.label("").props('data-testid="localisation"')
        drive = ui.label("").props('data-testid="drive"')
        truth = ui.label("").props('data-testid="truth"')
    clock = ui.label("").props('data-testid="clock"').classes("text-caption text-grey")
    alarms = ui.column().props('data-testid="alarms"')
    with ui.row():
        for name, text in (("pause", "Pause (B)"), ("resume", "Resume (A)"), ("acknowledge", "Acknowledge (Start)"),
                           ("accept_gps", "Accept GPS (Y)"), ("abort", "Abort")):
            button = ui.button(text, on_click=lambda _e, n=name: _press(console, n, token, source))
            button.props(f'data-testid="btn-{name}"' + ("" if console.control else " disable"))
        if not console.control:
            ui.label("view only (start with --console-control to act)").classes("text-grey")
    with ui.row().classes("w-full no-wrap"):
        with ui.column().classes("w-1/2"):
            colour = ui.toggle({"state": "by state", "flux": "by flux"}, value="state")
            field = ui.html("", sanitize=False).classes("w-full")
        with ui.column().classes("w-1/2"):
            closure = ui.label("").props('data-testid="closure"')
            chart = ui.echart({
                "animation": False, "xAxis": {"type": "value", "name": "s since closure"},
                "yAxis": {"type": "value", "name": "N2O ppb", "scale": True},
                "legend": {"data": ["N2O", "running fit"]},
                "series": [{"name": "N2O", "type": "scatter", "symbolSize": 4, "data": []},
                           {"name": "running fit", "type": "line", "showSymbol": False, "data": []}]}) \
                .classes("w-full h-64")
    columns = [{"name": c, "label": c, "field": c} for c in fmt.PLOT_HEADER]
    table = ui.table(columns=columns, rows=[], row_key="plot").props('data-testid="plots"').classes("w-full")
    state = {"seq": -1, "plots": None, "series": None}
    page_key = id(state)
    console.shown[page_key] = -1
    ui.context.client.on_disconnect(lambda: console.shown.pop(page_key, None))

    def refresh() -> None:
        s = console.bus.latest
        if s is None or s.seq == state["seq"]:
            return
        state["seq"] = console.shown[page_key] = s.seq
        where.text = fmt.where_line(s) + (f"  outcome {s.outcome}" if s.outcome else "")
        clock.text = f"t {s.t_s:.1f} s · snapshot {s.seq} of {s.wall_utc:.3f}"  # the latency benchmark reads it
        loc.text = fmt.localisation_line(s)
        drive.text = fmt.drive_line(s)
        truth.text = "" if s.true_speed_mps is None else \
            f"simulation truth: speed {abs(s.true_speed_mps):.2f} m/s, chamber {s.true_chamber}"
        field.content = field_svg(s, colour.value)
        alarms.clear()
        with alarms:
            for h in s.holds:
                ui.label(fmt.hold_line(h, s.t_s)).classes("text-red text-bold" if h.kind == "fault" else "text-orange")
            for f in s.faults[-5:]:
                ui.label(fmt.fault_line(f)).classes("text-red")
        if s.plots != state["plots"]:
            state["plots"] = s.plots
            table.rows = [dict(zip(fmt.PLOT_HEADER, fmt.plot_row(p))) for p in s.plots]
            table.update()
        c = s.closure
        closure.text = fmt.closure_line(c) if c is not None else "no closure under way"
        series = None if c is None else (c.t_s, c.fit)
        if series != state["series"]:
            state["series"] = series
            chart.options["series"][0]["data"] = [] if c is None else [[t, v] for t, v in zip(c.t_s, c.ppb)]
            fit = None if c is None else c.fit
            chart.options["series"][1]["data"] = [] if fit is None or not c.t_s else [
                [t, fit.intercept_ppb + fit.slope_ppb_per_s * t] for t in (c.t_s[0], c.t_s[-1])]
            chart.update()

    ui.timer(UPDATE_EVERY_S, refresh)


def _press(console: WebConsole, name: str, token: str | None, source: str) -> None:
    from nicegui import ui

    ok, text = console.act(name, token, source)
    ui.notify(f"{name}: {text}", type="positive" if ok else "warning")


class JournalFeed:
    """`missionbot console --db F`: the latest run's live summary (or the journal alone) as snapshots."""

    def __init__(self, db: str, every_s: float = 1.0):
        self.db, self.every_s = db, every_s
        self.bus = SnapshotBus()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="journal-feed", daemon=True)

    def start(self) -> "JournalFeed":
        self.poll()
        self._thread.start()
        return self

    def _loop(self) -> None:
        while not self._stop.wait(self.every_s):
            self.poll()

    def poll(self) -> None:
        from missionbot.console.status import status_of
        from missionbot.console.snapshot_json import snapshot_from_json
        from missionbot.console.journal_snapshot import snapshot_of_journal

        try:
            facts = status_of(self.db)
        except Exception as exc:  # a journal being written: next time
            logger.debug("journal feed: %s", exc)
            return
        snap = snapshot_from_json(facts["live"]) if facts["live"] else snapshot_of_journal(facts)
        latest = self.bus.latest
        if latest is None or snap.seq != latest.seq or snap.plots != latest.plots:
            self.bus.publish(snap)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
