"""The codec's pack and unpack functions, generated as Python source from a protocol's description.

For each message there is one decode factory and one encode factory: a factory takes a node's
constants (gateway.protocol.model.Conversion.constants) and returns the message's decode or
encode function with them bound, one expression per signal and no loop. The source of a factory
is a "unit": the factory's text plus the module-level names it reads, which are of two kinds:

- the shared names of `SHARED_HEADER` (the errors, float packing, `isfinite`), the same for every
  unit;
- the unit's own objects (`unit_objects`): its message class and, for a decoder, its enums,
  which the unit's enum tables are built from.

The codec runs a unit in one of two ways, with the same text:

- the units of the built-in protocols are written, all together, into
  gateway/protocol/wire_functions.py (`python dbc/generate.py` rewrites it with the DBC; the test
  suite checks that the checked-in file is what this module writes). A compiled build compiles
  that module with the rest of the control path;
- any other protocol's units (a plug-in's, a test's) are run with `exec` on first use.

The factories' parameters are typed (a node's constants are floats) and an encoder's message is
typed by its class, so that compiled code does the arithmetic on machine numbers; the interpreter
ignores the annotations. Compiled code refuses with a TypeError a value the interpreter takes (a
float in an int field) or refuses with an EncodeError (None): on a TypeError the codec encodes
the message again with the same unit run by the interpreter (`run_unit`), so that both builds
take and refuse the same values (tests/test_compiled_build.py holds them to it).
"""

from __future__ import annotations

import hashlib
import re
from functools import lru_cache
from pathlib import Path
from typing import Callable

from gateway.protocol.model import MessageSpec, NodeScaling, Protocol, Signal

DECODE, ENCODE = "decode", "encode"

SHARED_HEADER = """\
import struct
from math import isfinite
from struct import error as struct_error
from typing import Final

from gateway.protocol.model import DecodeError, EncodeError

FLOAT_PACK: Final = struct.Struct("<f").pack
FLOAT_UNPACK: Final = struct.Struct("<f").unpack_from
"""

GENERATED_PATH = Path(__file__).with_name("wire_functions.py")

# a node whose every constant has its type: the factory's parameters are typed from it
_PROBE = NodeScaling(motor_counts_per_rev=1, gear_ratio=1.0, rated_torque=1.0, load_counts_per_rev=1)


def tag(spec: MessageSpec) -> str:
    """The message's name in generated code: its class' module (less the package) and its name."""
    module = spec.cls.__module__.removeprefix("gateway.protocol.")
    return re.sub(r"\W", "_", f"{module}_{spec.name}")


def factory_name(kind: str, spec: MessageSpec) -> str:
    return f"{kind}_{tag(spec)}"


def unit_objects(kind: str, spec: MessageSpec) -> dict[str, type]:
    """The unit's own module-level names: its message class and, for decoding, its enums."""
    objects: dict[str, type] = {f"CLS_{tag(spec)}": spec.cls}
    if kind == DECODE:
        for k, s in enumerate(spec.signals):
            if s.conversion.enum is not None:
                objects[f"E_{tag(spec)}_{k}"] = s.conversion.enum
    return objects


def unit_source(kind: str, spec: MessageSpec) -> str:
    """The unit's text: its enum tables and its factory."""
    return _decode_unit(spec) if kind == DECODE else _encode_unit(spec)


def unit_digest(kind: str, spec: MessageSpec) -> str:
    return hashlib.sha256(unit_source(kind, spec).encode()).hexdigest()[:16]


@lru_cache(maxsize=None)
def run_unit(kind: str, spec: MessageSpec) -> Callable:
    """The unit's factory, from its text run by the interpreter: for a message the generated module
    lacks, and for the codec's second try at a message a compiled encoder refused."""
    env: dict = {}
    exec(compile(SHARED_HEADER, "<lashgate codec header>", "exec"), env)
    env.update(unit_objects(kind, spec))
    exec(compile(unit_source(kind, spec), f"<lashgate {kind} {spec.name}>", "exec"), env)
    return env[factory_name(kind, spec)]


# ------------------------------------------------------------------------------------ the units
def _parameters(spec: MessageSpec, *first: str) -> str:
    names: dict[str, str] = {}
    for s in spec.signals:
        for name, value in s.conversion.constants(_PROBE).items():
            names.setdefault(name, type(value).__name__)
    return ", ".join([*first, *(f"{n}: {t}" for n, t in names.items())])


def _decode_unit(spec: MessageSpec) -> str:
    t = tag(spec)
    head: list[str] = []
    lines = [f"def {factory_name(DECODE, spec)}({_parameters(spec, 'LABEL: str', 'NODE: int')}):",
             f"    cls = CLS_{t}"]
    body = ["    def decode(data):"]
    if any(not s.is_float for s in spec.signals):
        body.append("        raw = int.from_bytes(data, 'little')")
    if any(s.is_float for s in spec.signals):
        lines.append("    unpack = FLOAT_UNPACK")
    args = ["NODE"] if spec.per_node else []
    for k, s in enumerate(spec.signals):
        v = f"v{k}"
        if s.is_float:
            body.append(f"        {v} = unpack(data, {s.start // 8})[0]")
        else:
            body.append(f"        {v} = (raw >> {s.start}) & {(1 << s.length) - 1}")
            if s.signed:
                body.append(f"        if {v} & {1 << (s.length - 1)}: {v} -= {1 << s.length}")
        table = ""
        if s.conversion.enum is not None:
            table = f"t{k}"
            head.append(f"T_{t}_{k}: Final = {{int(e): e for e in E_{t}_{k}}}")
            lines.append(f"    {table} = T_{t}_{k}")
            body.append(f"        if {v} not in {table}: raise DecodeError(f'{{LABEL}}: reserved {s.name} {{{v}}}')")
        args.append(s.conversion.decode.format(v=v, f=repr(s.factor), table=table))
    body += [f"        return cls({', '.join(args)})", "    return decode"]
    return "\n".join(head + ([""] if head else []) + lines + body) + "\n"


def _encode_unit(spec: MessageSpec) -> str:
    lines = [f"def {factory_name(ENCODE, spec)}({_parameters(spec, 'LABEL: str')}):"]
    if any(s.is_float for s in spec.signals):
        lines.append("    pack = FLOAT_PACK")
    # typed by the message's class: compiled, every field is read as a machine number, and a value
    # not of its field's type is a TypeError (the codec then runs this unit interpreted, see
    # Codec.encode)
    lines += [f"    def encode(m: CLS_{tag(spec)}):", "        raw = 0"]
    for k, s in enumerate(spec.signals):
        x = f"m.{s.field}"
        refuse = f"raise EncodeError(f'{{LABEL}}: the value {{{x}!r}} does not fit signal \"{s.name}\"')"
        r = f"r{k}"
        if s.is_float:  # finite and within a single's range, or refused
            lines += ["        try:", f"            x{k} = {s.conversion.encode.format(x=x, f=repr(s.factor))}",
                      "        except (ValueError, OverflowError, TypeError, AttributeError):",
                      f"            {refuse} from None",
                      f"        if not isfinite(x{k}): {refuse}",
                      "        try:", f"            {r} = int.from_bytes(pack(x{k}), 'little')",
                      "        except (OverflowError, struct_error):", f"            {refuse} from None"]
        else:
            lines += ["        try:", f"            {r} = {s.conversion.encode.format(x=x, f=repr(s.factor))}",
                      "        except (ValueError, OverflowError, TypeError, AttributeError):",
                      f"            {refuse} from None"]
            lines += _fit(s, r, refuse)
        lines.append(f"        raw |= ({r} & {(1 << s.length) - 1}) << {s.start}")
    lines += [f"        return raw.to_bytes({spec.length}, 'little')", "    return encode"]
    return "\n".join(lines) + "\n"


def _fit(s: Signal, r: str, refuse: str) -> list[str]:
    lo, hi = s.raw_range
    if s.conversion.wraps:  # a wrapping register: taken modulo its width
        return [f"        {r} = ({r} - {lo}) % {1 << s.length} + {lo}"]
    return [f"        if {r} < {lo} or {r} > {hi}: {refuse}"]


# ------------------------------------------------------------------------- the generated module
def built_in_protocols() -> tuple[Protocol, ...]:
    from gateway.protocol.cia402.messages import CIA402
    from gateway.protocol.native import NATIVE
    from gateway.protocol.odrive.messages import ODRIVE
    from gateway.protocol.recording import RECORDING
    return NATIVE, ODRIVE, CIA402, RECORDING


def module_source(protocols: tuple[Protocol, ...]) -> str:
    """gateway/protocol/wire_functions.py: every unit of the protocols' messages (a message two
    protocols share once), and `FACTORIES`, each factory by name with its unit's digest."""
    specs: dict[str, MessageSpec] = {}
    for p in protocols:
        for spec in p.messages:
            if not spec.remote:
                specs.setdefault(tag(spec), spec)
    imports: dict[str, tuple[str, str]] = {}
    units, entries = [], []
    for spec in specs.values():
        for kind in (DECODE, ENCODE):
            for alias, obj in unit_objects(kind, spec).items():
                imports[alias] = (obj.__module__, obj.__qualname__)
            units.append(unit_source(kind, spec))
            entries.append(f"    {factory_name(kind, spec)!r}: ({factory_name(kind, spec)}, "
                           f"{unit_digest(kind, spec)!r}),")
    lines = ['"""The codec\'s pack and unpack functions of the built-in protocols: generated by',
             "gateway.protocol.codegen (`python dbc/generate.py` rewrites this file). Do not edit.",
             '"""', "", SHARED_HEADER.rstrip("\n")]
    for alias, (module, name) in sorted(imports.items()):
        lines.append(f"from {module} import {name} as {alias}")
    lines.append("")
    for unit in units:
        lines += ["", unit.rstrip("\n"), ""]
    lines += ["", "FACTORIES: Final = {", *entries, "}"]
    return "\n".join(lines) + "\n"

