"""Bits a classic CAN frame takes on the wire.

Frame lengths follow linux/can/length.h for classic CAN with 11-bit IDs: 47 + 8·DLC bits
without stuffing (SOF to EOF plus the 3-bit intermission), plus at most one stuff bit per four
bits of the 34 + 8·DLC bits from SOF to the CRC (worst case: 135 bits for 8 bytes).
"""

from __future__ import annotations


def frame_bits(dlc: int, worst: bool = True) -> int:
    bits = 47 + 8 * dlc
    stuffable = 34 + 8 * dlc
    return bits + ((stuffable - 1) // 4 if worst else stuffable // 20)  # typical: ~5 % stuffing
