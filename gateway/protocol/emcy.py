"""CiA 301 / CiA 402 emergency error codes in words, for every message that reports one."""

from __future__ import annotations

CODES = {
    0x0000: "no error",
    0x1000: "generic error",
    0x2310: "continuous over-current",
    0x2320: "short circuit at the outputs",
    0x3210: "DC link over-voltage",
    0x3220: "DC link under-voltage",
    0x4210: "excess temperature of the device",
    0x4310: "excess temperature of the drive",
    0x5000: "device hardware",
    0x5441: "safe torque off active",
    0x6100: "internal software",
    0x7121: "motor blocked",
    0x7305: "incremental sensor 1 fault",
    0x7306: "incremental sensor 2 fault",
    0x8110: "CAN overrun (objects lost)",
    0x8120: "CAN in error passive mode",
    0x8130: "life guard or heartbeat error",
    0x8140: "recovered from bus off",
    0x8250: "RPDO timeout",
    0x8611: "following error",
}
GROUPS = {0x1: "generic", 0x2: "current", 0x3: "voltage", 0x4: "temperature", 0x5: "device hardware",
          0x6: "device software", 0x7: "additional modules", 0x8: "monitoring", 0x9: "external error",
          0xF: "additional functions", 0xFF: "device specific"}


def emcy_words(code: int) -> str:
    """The code's meaning: its own where the tables name it, else its group's."""
    if code in CODES:
        return CODES[code]
    if code >> 8 == 0xFF:
        return "device specific"
    return GROUPS.get(code >> 12, "unknown") + " (unlisted code)"
