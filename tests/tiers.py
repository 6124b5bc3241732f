"""The cores' lock between pytest-xdist workers: a test marked `wallclock` runs alone."""
import contextlib
import fcntl
import os
import tempfile

ALONE = ("wallclock",)


@contextlib.contextmanager
def cores(run: str | None, alone: bool, directory: str | None = None):
    """A readers-writer lock with the writer first, on two files named by the test run. A test that
    must run alone takes the turnstile, so no new test starts while it waits for those in flight."""
    if run is None:
        yield
        return
    base = os.path.join(directory or tempfile.gettempdir(), f"missionbot-tests-{run}")
    with open(base + ".turnstile", "a") as turnstile, open(base + ".cores", "a") as held:
        fcntl.flock(turnstile, fcntl.LOCK_EX)
        fcntl.flock(held, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
        if not alone:
            fcntl.flock(turnstile, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(held, fcntl.LOCK_UN)
            fcntl.flock(turnstile, fcntl.LOCK_UN)
