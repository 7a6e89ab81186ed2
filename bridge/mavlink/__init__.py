"""MAVLink plumbing every link shares: endpoints, signing, counters, frame buffers.

Owns the pymavlink-style URL endpoints (UDP, TCP, serial), MAVLink 2 signing and
the links' counters. Knows no physics and no vehicle: may import pymavlink and
nothing of ``sitl``.
"""
