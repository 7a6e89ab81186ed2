"""The built-in autopilot: it flies on sensor readings (or on ground truth), never the simulator.

Subpackages: ``estimator`` (readings in, an ``Estimate`` out), ``control`` (the
laws, L1 guidance, the runway take-off and landing laws), ``mission`` (items, the
executor, mission files), ``flight`` (the closed loop). Modules: ``autopilot`` (the
``Autopilot`` and its update recipe, commands and mode changes), ``modes`` (ArduPlane's
modes, the pilot's sticks), ``status`` (events and the last update's status),
``navigation`` (the position in the home frame, the modes' targets, L1 on them),
``runway`` (take-off and landing sequencing), ``failsafe`` and ``gps_hold`` (the
failsafes and the GPS-loss hold they fly), ``sticks`` (MANUAL, STABILIZE, FBWA),
``params`` and ``param_table`` (the gains and their ArduPlane names). May import the
bottom modules, ``model.state``, ``sim.faults`` (the ``SIM_*`` parameters) and its
own subpackages; ``flight`` may import every sitl package.
"""
