"""How far a tlog written by a signalled ``sitl fly`` reaches, read as a user reads it.

``recorded_until_s`` checks that the file is whole (every record a complete frame,
bridge.recording.tlog.read_records) and that pymavlink (``mavutil``, the reader of
mavlogdump.py) reads every record to the end, then gives the simulated time [s] at
which the last recorded physics step started: its HIL_ACTUATOR_CONTROLS from the
simulator (system 1, component 51) carries it as ``time_usec``.
"""

from pathlib import Path

from bridge.recording.format import SIM_COMPONENT_ID, SIM_SYSTEM_ID
from bridge.recording.tlog import read_messages, read_records

US_PER_S = 1e6


def recorded_until_s(path: Path) -> float:
    """The start [s, simulated] of the last step in the tlog at ``path`` (see the module)."""
    records = sum(1 for _ in read_records(path))  # TlogError if a record is cut
    messages = [message for _, message in read_messages(path)]
    assert len(messages) == records, f"pymavlink read {len(messages)} of {records} records"
    steps = [
        m.time_usec
        for m in messages
        if m.get_type() == "HIL_ACTUATOR_CONTROLS"
        and (m.get_srcSystem(), m.get_srcComponent()) == (SIM_SYSTEM_ID, SIM_COMPONENT_ID)
    ]
    assert steps, "no physics step recorded"
    return steps[-1] / US_PER_S
