"""What makes two campaign results comparable: the code that ran them (the package version and a
digest of its source files) and the spec they came from (a digest of its content and of every
mission file it names). Stored in DIR/campaign.json; checked on every Dask worker at start."""
from __future__ import annotations

import functools
import hashlib
import json
import logging
from pathlib import Path

logger = logging.getLogger(__name__)

PACKAGE = Path(__file__).resolve().parent.parent


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``<version>+<digest of the package's .py, .yaml and .eds files>``: equal only for the same code."""
    from missionbot import __version__

    digest = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*")):
        if path.suffix in (".py", ".yaml", ".eds") and "__pycache__" not in path.parts:
            digest.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + path.read_bytes() + b"\0")
    return f"{__version__}+{digest.hexdigest()[:12]}"


def spec_hash(spec) -> str:
    """A digest of what the spec asks for: its fields and the texts of its mission and robot files
    (not where the spec file lies, so a copied spec is the same campaign)."""
    from missionbot.campaign.spec import mission_file

    content = {k: v for k, v in vars(spec).items() if k != "source"}
    texts = []
    for item in spec.missions:
        if isinstance(item, str):
            path = mission_file(spec.source, item)
            texts.append(path.read_text() if path else item)
    if spec.robot:
        from missionbot.config.robot import robot_path

        texts.append(robot_path(spec.robot).read_text())
    blob = json.dumps([content, texts], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


# The probe the engine runs on every worker at start. Compiled here into a function of no module,
# so that it travels by value: a worker without missionbot can run it and say so.
_PROBE_SOURCE = '''
def probe():
    try:
        from missionbot.campaign.version import code_version
    except Exception as exc:
        return "missing: " + type(exc).__name__ + ": " + str(exc)
    return code_version()
'''


def worker_probe():
    namespace = {"__name__": "missionbot_worker_probe"}
    exec(compile(_PROBE_SOURCE, "<missionbot worker probe>", "exec"), namespace)
    return namespace["probe"]


class CampaignError(RuntimeError):
    """A campaign that must not go on as asked (another spec or code in DIR, a worker without the
    package or with another version of it): the message says what and what to do."""


class VersionMismatch(CampaignError):
    pass
