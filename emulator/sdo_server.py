"""An SDO server (CiA 301) over an object dictionary read from an EDS. Sans-I/O.

It answers expedited and segmented uploads and downloads, one transfer at a time, and aborts
with the standard codes: an object or sub-index that does not exist, a read-only or write-only
object, a size that does not match the type, a value out of range, a toggle bit out of step, a
command it does not know. The EDS is parsed by the canopen package; values are kept here, and a
device may read some of them live (`live`) or check writes before they take effect (`check`).
"""

from __future__ import annotations

from typing import Callable

import canopen
from canopen.objectdictionary import ObjectDictionary, ODVariable

NO_OBJECT, NO_SUBINDEX = 0x06020000, 0x06090011
READ_ONLY, WRITE_ONLY = 0x06010002, 0x06010001
LENGTH_MISMATCH, VALUE_RANGE = 0x06070010, 0x06090030
TOGGLE, UNKNOWN_COMMAND, GENERAL = 0x05030000, 0x05040001, 0x08000000


class SdoAbort(Exception):
    def __init__(self, code: int):
        super().__init__(f"SDO abort 0x{code:08X}")
        self.code = code


def load_dictionary(eds: str, node: int) -> ObjectDictionary:
    return canopen.import_od(eds, node)


class SdoServer:
    def __init__(self, od: ObjectDictionary,
                 live: Callable[[int, int], int | None] = lambda index, sub: None,
                 check: Callable[[int, int, int], int | None] = lambda index, sub, value: None):
        self.od = od
        self.live = live  # (index, sub) -> the value now, or None to use the stored one
        self.check = check  # (index, sub, value) -> an abort code refusing the write, or None
        self.values: dict[tuple[int, int], object] = {}
        self._upload: tuple[bytes, int] | None = None  # the data of a segmented upload and the toggle expected
        self._download: tuple[int, int, bytearray, int, int] | None = None  # index, sub, data, size, toggle
        self.transfers = 0

    # ------------------------------------------------------------------ values
    def variable(self, index: int, sub: int) -> ODVariable:
        obj = self.od.get(index)
        if obj is None:
            raise SdoAbort(NO_OBJECT)
        if isinstance(obj, ODVariable):
            if sub != 0:
                raise SdoAbort(NO_SUBINDEX)
            return obj
        var = obj.get(sub)
        if var is None:
            raise SdoAbort(NO_SUBINDEX)
        return var

    def value(self, index: int, sub: int = 0):
        live = self.live(index, sub)
        if live is not None:
            return live
        if (index, sub) in self.values:
            return self.values[(index, sub)]
        return self.variable(index, sub).default

    def write(self, index: int, sub: int, value) -> None:
        """Store a value as a download would (checked by the device first)."""
        var = self.variable(index, sub)
        if not var.writable:
            raise SdoAbort(READ_ONLY)
        if (var.min is not None and value < var.min) or (var.max is not None and value > var.max):
            raise SdoAbort(VALUE_RANGE)
        refused = self.check(index, sub, value)
        if refused is not None:
            raise SdoAbort(refused)
        self.values[(index, sub)] = value

    # ------------------------------------------------------------------ frames
    def on_request(self, data: bytes) -> bytes:
        """The response to one SDO request frame (8 bytes in, 8 bytes out)."""
        if len(data) != 8:
            return _abort(0, 0, GENERAL)
        ccs = data[0] >> 5
        index, sub = int.from_bytes(data[1:3], "little"), data[3]
        try:
            if ccs == 1:
                return self._initiate_download(data, index, sub)
            if ccs == 0:
                return self._download_segment(data)
            if ccs == 2:
                return self._initiate_upload(index, sub)
            if ccs == 3:
                return self._upload_segment(data)
            if ccs == 4:  # an abort from the client ends what was under way
                self._upload = self._download = None
                return b""
            raise SdoAbort(UNKNOWN_COMMAND)
        except SdoAbort as exc:
            self._upload = self._download = None
            return _abort(index, sub, exc.code)

    def _initiate_upload(self, index: int, sub: int) -> bytes:
        var = self.variable(index, sub)
        if not var.readable:
            raise SdoAbort(WRITE_ONLY)
        raw = var.encode_raw(self.value(index, sub))
        head = bytes([0, *index.to_bytes(2, "little"), sub])
        if len(raw) <= 4:
            self.transfers += 1
            return bytes([0x43 | ((4 - len(raw)) << 2)]) + head[1:] + raw.ljust(4, b"\0")
        self._upload = (raw, 0)
        return bytes([0x41]) + head[1:] + len(raw).to_bytes(4, "little")

    def _upload_segment(self, data: bytes) -> bytes:
        if self._upload is None:
            raise SdoAbort(UNKNOWN_COMMAND)
        raw, toggle = self._upload
        if (data[0] >> 4) & 1 != toggle:
            raise SdoAbort(TOGGLE)
        chunk, rest = raw[:7], raw[7:]
        last = not rest
        self._upload = None if last else (rest, toggle ^ 1)
        if last:
            self.transfers += 1
        return bytes([(toggle << 4) | ((7 - len(chunk)) << 1) | int(last)]) + chunk.ljust(7, b"\0")

    def _initiate_download(self, data: bytes, index: int, sub: int) -> bytes:
        var = self.variable(index, sub)
        if not var.writable:
            raise SdoAbort(READ_ONLY)
        expedited, sized = data[0] & 0x02, data[0] & 0x01
        ok = bytes([0x60]) + data[1:4] + b"\0\0\0\0"
        if expedited:
            n = 4 - ((data[0] >> 2) & 0x03) if sized else 4
            self._store(var, index, sub, data[4:4 + n])
            return ok
        size = int.from_bytes(data[4:8], "little") if sized else -1
        self._download = (index, sub, bytearray(), size, 0)
        return ok

    def _download_segment(self, data: bytes) -> bytes:
        if self._download is None:
            raise SdoAbort(UNKNOWN_COMMAND)
        index, sub, buf, size, toggle = self._download
        if (data[0] >> 4) & 1 != toggle:
            raise SdoAbort(TOGGLE)
        buf += data[1:8 - ((data[0] >> 1) & 0x07)]
        reply = bytes([0x20 | (toggle << 4)]) + b"\0" * 7
        if data[0] & 0x01:  # the last segment
            self._download = None
            if size >= 0 and len(buf) != size:
                raise SdoAbort(LENGTH_MISMATCH)
            self._store(self.variable(index, sub), index, sub, bytes(buf))
        else:
            self._download = (index, sub, buf, size, toggle ^ 1)
        return reply

    def _store(self, var: ODVariable, index: int, sub: int, raw: bytes) -> None:
        fixed = var.data_type not in canopen.objectdictionary.DATA_TYPES  # strings and domains have any length
        if fixed and len(raw) != len(var.encode_raw(var.default or 0)):
            raise SdoAbort(LENGTH_MISMATCH)
        self.write(index, sub, var.decode_raw(raw))
        self.transfers += 1


def _abort(index: int, sub: int, code: int) -> bytes:
    return bytes([0x80, *index.to_bytes(2, "little"), sub]) + code.to_bytes(4, "little")
