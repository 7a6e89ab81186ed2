"""FlightGear's FGNetFDM (version 24) decoded from its header's field list, for the tests.

Written from FlightGear's src/Network/net_fdm.hxx (class FGNetFDM,
FG_NET_FDM_VERSION 24), field by field with its C types and array lengths, in network
byte order; it shares nothing with bridge.flightgear.fdm's encoder.
"""

import struct

FT = 0.3048
KT = 1852.0 / 3600.0
# (name, C type, count) in net_fdm.hxx's order; FG_MAX_ENGINES 4, FG_MAX_WHEELS 3,
# FG_MAX_TANKS 4
NET_FDM_FIELDS = [
    ("version", "uint32_t", 1), ("padding", "uint32_t", 1),
    ("longitude", "double", 1), ("latitude", "double", 1), ("altitude", "double", 1),
    ("agl", "float", 1), ("phi", "float", 1), ("theta", "float", 1), ("psi", "float", 1),
    ("alpha", "float", 1), ("beta", "float", 1),
    ("phidot", "float", 1), ("thetadot", "float", 1), ("psidot", "float", 1),
    ("vcas", "float", 1), ("climb_rate", "float", 1),
    ("v_north", "float", 1), ("v_east", "float", 1), ("v_down", "float", 1),
    ("v_wind_body_north", "float", 1), ("v_wind_body_east", "float", 1),
    ("v_wind_body_down", "float", 1),
    ("A_X_pilot", "float", 1), ("A_Y_pilot", "float", 1), ("A_Z_pilot", "float", 1),
    ("stall_warning", "float", 1), ("slip_deg", "float", 1),
    ("num_engines", "uint32_t", 1), ("eng_state", "uint32_t", 4),
    ("rpm", "float", 4), ("fuel_flow", "float", 4), ("fuel_px", "float", 4),
    ("egt", "float", 4), ("cht", "float", 4), ("mp_osi", "float", 4), ("tit", "float", 4),
    ("oil_temp", "float", 4), ("oil_px", "float", 4),
    ("num_tanks", "uint32_t", 1), ("fuel_quantity", "float", 4),
    ("num_wheels", "uint32_t", 1), ("wow", "uint32_t", 3),
    ("gear_pos", "float", 3), ("gear_steer", "float", 3), ("gear_compression", "float", 3),
    ("cur_time", "uint32_t", 1), ("warp", "int32_t", 1), ("visibility", "float", 1),
    ("elevator", "float", 1), ("elevator_trim_tab", "float", 1),
    ("left_flap", "float", 1), ("right_flap", "float", 1),
    ("left_aileron", "float", 1), ("right_aileron", "float", 1),
    ("rudder", "float", 1), ("nose_wheel", "float", 1),
    ("speedbrake", "float", 1), ("spoilers", "float", 1),
]  # fmt: skip
C_TYPES = {"uint32_t": (">I", 4), "int32_t": (">i", 4), "float": (">f", 4), "double": (">d", 8)}
FT = 0.3048
KT = 1852.0 / 3600.0


def decode(packet: bytes) -> dict:
    """Each field of net_fdm.hxx at its offset (a value, or a list for an array)."""
    out, offset = {}, 0
    for name, ctype, count in NET_FDM_FIELDS:
        fmt, size = C_TYPES[ctype]
        values = [struct.unpack_from(fmt, packet, offset + i * size)[0] for i in range(count)]
        out[name] = values[0] if count == 1 else values
        offset += size * count
    out["_size"] = offset
    return out
