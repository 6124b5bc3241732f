"""The one way the tests run a whole lockstep mission: `from runs import lockstep`."""
from pathlib import Path

from missionbot.config.mission import load_mission
from missionbot.config.robot import load_robot
from missionbot.config.scenario import load_scenario
from missionbot.sim.pad import load_pad_script
from missionbot.wiring.run import RunOptions, run_mission

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "missions" / "demo.yaml"
# the demo's plots and tasks with 10 s and 8 s measurements: for tests of fault handling and
# recovery rather than of fluxes (a third of the demo's simulated time)
DEMO_SHORT = ROOT / "missions" / "demo-short.yaml"


def lockstep(directory, mission=DEMO_SHORT, robot=None, scenario=None, pad=None, **options) -> dict:
    """Run MISSION (a file or a Mission) on the simulated robot in lockstep; return its summary.

    The journal is DIRECTORY/j.db, nothing is recorded and the run ends at 300 simulated seconds,
    unless OPTIONS (RunOptions' fields) say otherwise. SCENARIO is a file or a Scenario; its own
    pad script is played unless PAD gives one."""
    robot = robot or load_robot("field")
    pad = options.pop("pad_script", pad)
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    if pad is None and scenario is not None and scenario.pad:
        pad = load_pad_script(scenario.pad, robot.pad)
    if isinstance(mission, (str, Path)):
        mission = load_mission(mission)
    fields = {"db": str(Path(directory) / "j.db"), "record": False, "max_sim_s": 300.0} | options
    return run_mission(mission, robot, RunOptions(scenario=scenario, pad_script=pad, **fields))
