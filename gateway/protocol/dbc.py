"""The DBC of a protocol, written from its description (gateway.protocol.model).

The DBC is for tools (cantools, SavvyCAN, candump decoders, a logger); the codec does not read
it. `python dbc/generate.py` rewrites dbc/lashgate.dbc, and the test suite checks that the
checked-in file is what this module produces.
"""

from __future__ import annotations

from gateway.protocol.model import MessageSpec, Protocol


def _fmt(x: float) -> str:
    return f"{x:.10g}"


def render(protocol: Protocol, *others: Protocol) -> str:
    """The DBC of a protocol, with the messages of `others` (on the same nodes) after its own."""
    nodes = list(protocol.nodes)
    drives = [f"DRIVE{n}" for n in nodes]
    senders = sorted({m.sender for p in (protocol, *others) for m in p.messages if m.sender != "DRIVE"})
    lines = ['VERSION "lashgate 1"', "", "NS_ :", "    CM_", "    VAL_", "", "BS_:", "",
             "BU_: " + " ".join(senders + drives), ""]
    comments = [f'CM_ "{protocol.comment}";'] if protocol.comment else []
    values: list[str] = []
    float_types: list[str] = []

    def emit(msg: MessageSpec, frame_id: int, name: str, sender: str, receivers: str) -> None:
        lines.append(f"BO_ {frame_id} {name}: {msg.length} {sender}")
        for s in msg.signals:
            lo, hi = s.bounds()
            sign = "-" if s.signed or s.is_float else "+"
            lines.append(f' SG_ {s.name} : {s.start}|{s.length}@1{sign} ({_fmt(s.factor)},0) '
                         f'[{_fmt(lo)}|{_fmt(hi)}] "{s.unit}" {receivers}')
            comments.append(f'CM_ SG_ {frame_id} {s.name} "{s.comment}";')
            if s.choices:
                pairs = " ".join(f'{v} "{label}"' for v, label in s.choices)
                values.append(f"VAL_ {frame_id} {s.name} {pairs} ;")
            if s.is_float:
                float_types.append(f"SIG_VALTYPE_ {frame_id} {s.name} : 1;")
        lines.append("")
        comments.append(f'CM_ BO_ {frame_id} "{msg.comment}";')

    for p in (protocol, *others):
        flag = 0x80000000 if p.extended else 0  # a DBC marks a 29-bit identifier by bit 31
        messages = [m for m in p.messages if not m.remote]  # requests are remote frames, not messages
        for m in messages:
            if not m.per_node:
                emit(m, flag | p.frame_id(m.ident, 0), m.name, m.sender, ",".join(drives))
        for n in nodes:
            for m in messages:
                if m.per_node:
                    sender = f"DRIVE{n}" if m.sender == "DRIVE" else m.sender
                    receiver = f"DRIVE{n}" if m.sender == "GATEWAY" else "GATEWAY"
                    emit(m, flag | p.frame_id(m.ident, n), f"{m.name}_{n}", sender, receiver)
    return "\n".join(lines + comments + [""] + values + ([""] + float_types if float_types else [])) + "\n"
