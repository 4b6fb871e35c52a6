"""Reader/writer of fgmcal recordings (format: include/fgmcal/recording.h).

Header (32 bytes): magic b"FGMREC\\r\\n", u32 version (1), u32 kind (1 raw, 2 ssl),
f64 created, 8 reserved. Records: u32 payload length, u32 CRC-32 of topic+payload,
f64 receive time, u16 topic length, topic, payload. Little endian.
"""
import struct
import time
import zlib

MAGIC = b"FGMREC\r\n"
KIND_RAW, KIND_SSL = 1, 2


class RecordingReader:
    """Iterates (recv_time, topic, payload) over the complete records; a torn or
    corrupt tail is skipped and reported in .torn / .tail_message."""

    def __init__(self, path):
        self.path = path
        self.f = open(path, "rb")
        h = self.f.read(32)
        if len(h) < 32 or h[:8] != MAGIC:
            raise ValueError(f"{path}: not an fgmcal recording")
        version, self.kind = struct.unpack_from("<II", h, 8)
        if version != 1:
            raise ValueError(f"{path}: recording version {version} is not supported")
        self.torn = False
        self.tail_message = ""

    def __iter__(self):
        while True:
            pos = self.f.tell()
            h = self.f.read(18)
            if not h:
                return
            if len(h) < 18:
                return self._tear(pos, "incomplete record header")
            length, crc, t, tlen = struct.unpack("<IIdH", h)
            body = self.f.read(tlen + length)
            if len(body) < tlen + length:
                return self._tear(pos, "incomplete record")
            if zlib.crc32(body) != crc:
                return self._tear(pos, "checksum mismatch")
            yield t, body[:tlen].decode(), body[tlen:]

    def _tear(self, pos, why):
        self.torn = True
        self.tail_message = f"{self.path}: torn tail at byte {pos} ({why})"

    def close(self):
        self.f.close()


class RecordingWriter:
    def __init__(self, path, kind=KIND_SSL):
        self.f = open(path, "wb")
        self.f.write(MAGIC + struct.pack("<IId", 1, kind, time.time()) + b"\0" * 8)

    def append(self, recv_time, topic, payload):
        tb = topic.encode()
        self.f.write(struct.pack("<IIdH", len(payload), zlib.crc32(tb + payload), recv_time, len(tb)) + tb + payload)

    def close(self):
        self.f.close()


def read_recording(path):
    """All frames (SSL, DSL, GSE, GSM) of a recording as fgmclient.Frame objects;
    spin fits (topics fgs/<probe>, another message) are left out."""
    from .frames import frame_from_ssl
    r = RecordingReader(path)
    if r.kind != KIND_SSL:
        raise ValueError(f"{path}: a raw recording; calibrate it first (fgmcal apply)")
    frames = [frame_from_ssl(p, t) for _, t, p in r if not t.startswith("fgs/")]
    r.close()
    return frames
