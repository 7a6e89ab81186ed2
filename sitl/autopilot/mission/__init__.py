"""Missions: the items, the executor that sequences them, and mission files.

Owns ``MissionItem`` and the executor (``executor``), and the QGroundControl
``.plan`` and ``QGC WPL 110`` readers and writers (``files``). May import
``sitl.autopilot.control`` (guidance geometry), ``sitl.geodesy`` and
``sitl.constants``.
"""
