"""What a runner of an external autopilot tells the one who launched it (``RunHooks``).

The link runners (bridge.px4.run, bridge.ardupilot.run) call these when a launcher
(bridge.px4.launch, bridge.ardupilot.launch) drives them: ``bound`` once their
link listens (the autopilot is started then), ``after_step`` after each physics
step, ``idle`` while no autopilot talks (waiting for it to connect, or between
packets). Returning False from ``after_step`` or ``idle`` ends the run as its
duration would. The defaults do nothing and never end it.
"""

from typing import Any

from sitl.sim.world import World


class RunHooks:
    """The launcher's hooks (module docstring)."""

    def bound(self, link: Any) -> None:
        """The link listens (a bridge.ardupilot.link.ArduPilotLink or bridge.px4.link.Px4Link)."""

    def after_step(self, world: World) -> bool:
        """After each physics step; False ends the run."""
        return True

    def idle(self) -> bool:
        """While no autopilot talks (every STOP_CHECK_S at most); False ends the run."""
        return True
