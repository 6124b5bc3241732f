"""The tiers' lock: a test that runs alone waits for those in flight and keeps new ones out;
other tests run side by side."""
import multiprocessing as mp
import time

import pytest
from tiers import cores

pytestmark = pytest.mark.wallclock


def _hold(directory, alone, seconds, entered, out):
    with cores("t", alone, directory):
        entered.set()
        out.put(("in", time.monotonic()))
        time.sleep(seconds)
        out.put(("out", time.monotonic()))


def _spawn(directory, alone, seconds, ctx, out):
    entered = ctx.Event()
    p = ctx.Process(target=_hold, args=(directory, alone, seconds, entered, out))
    p.start()
    assert entered.wait(10)
    return p


def test_a_test_that_runs_alone_waits_for_the_one_in_flight_and_keeps_the_next_out(tmp_path):
    ctx = mp.get_context("fork")
    out = ctx.Queue()
    shared = _spawn(str(tmp_path), False, 0.6, ctx, out)
    t0 = time.monotonic()
    with cores("t", True, str(tmp_path)):
        waited = time.monotonic() - t0
        late = ctx.Process(target=_hold, args=(str(tmp_path), False, 0.0, ctx.Event(), out))
        late.start()
        time.sleep(0.4)
        assert late.is_alive()  # the next shared test has not started beside the one running alone
        released = time.monotonic()
    late.join(10)
    shared.join(10)
    events = [out.get(timeout=5) for _ in range(4)]
    assert waited >= 0.4, waited  # it waited for the test in flight
    late_in = [t for kind, t in events if kind == "in"][-1]
    assert late_in >= released


def test_tests_that_share_the_cores_run_side_by_side(tmp_path):
    ctx = mp.get_context("fork")
    out = ctx.Queue()
    first = _spawn(str(tmp_path), False, 1.0, ctx, out)
    t0 = time.monotonic()
    with cores("t", False, str(tmp_path)):
        assert time.monotonic() - t0 < 0.5
    first.join(10)


def test_one_process_takes_no_lock(tmp_path):
    with cores(None, True, str(tmp_path)):
        assert not list(tmp_path.iterdir())
