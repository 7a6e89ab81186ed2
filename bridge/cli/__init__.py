"""The ``sitl`` command line: one module per command, ``main`` dispatching them.

The only place that parses arguments; every command calls into ``bridge`` and
``sitl``. ``python -m bridge.cli`` is the same as the ``sitl`` script.
"""
