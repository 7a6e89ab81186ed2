"""Flying in-process: World -> sensors -> estimator -> autopilot -> World, as a loop.

Owns the steppable ``FlightLoop``, its log and the summary figures of a flight,
and the start conditions of a mission (air start, runway). May import every sitl
package; the runners in ``bridge.run`` drive it.
"""
