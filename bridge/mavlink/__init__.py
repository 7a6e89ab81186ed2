"""MAVLink plumbing every link shares: the dialect, units, URLs, endpoints, signing.

Owns the one pymavlink dialect import (``dialect``), the saturating converters to
MAVLink's integer units (``units``), the link URLs (``url``), the pymavlink-style
endpoints (UDP, TCP), MAVLink 2 signing and the links' counters. Knows no physics
and no vehicle: may import pymavlink and nothing of ``sitl``.
"""
