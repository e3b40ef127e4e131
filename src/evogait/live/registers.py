"""The AX-12's control table as the bus uses it (Protocol 1.0): addresses, error bits.

The register addresses read and written by ``Bus``, the compliance slopes an AX-12 tells
apart, and the text of each bit of a status packet's error byte.
"""

from __future__ import annotations

ADDR_CW_LIMIT = 6
ADDR_TORQUE_ENABLE = 24
ADDR_CW_SLOPE = 28
ADDR_GOAL_POSITION = 30
ADDR_PRESENT_POSITION = 36
PROTOCOL_VERSION = 1.0
COMPLIANCE_SLOPES = (2, 4, 8, 16, 32, 64, 128)
"""The 7 compliance slopes an AX-12 tells apart (addresses 28/29); 32 is the default."""
ERROR_BITS = {
    0: "input voltage error (battery low or supply out of range)",
    1: "angle limit error (goal outside its CW/CCW limit registers 6/8)",
    2: "overheating error",
    3: "range error",
    4: "checksum error",
    5: "overload error",
    6: "instruction error",
}


def describe_error_bits(error: int) -> str:
    """'overload error, angle limit error' for a status packet's error byte."""
    return ", ".join(text for bit, text in ERROR_BITS.items() if error & (1 << bit))
