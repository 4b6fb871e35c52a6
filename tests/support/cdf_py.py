"""An independent CDF v3 writer and reader for the tests, written from
../shared/spec/CDF.md section 5 (the record layouts), sharing no code with
fgmcal's C++ reader and writer: the L1 files the tests calibrate are made
here, in the mission's layout, and fgmcal's CDF output is read back here
value for value (bit for bit) beside JCDF.

Writer: zVariables, encoding 6 (little-endian) or 1 (big-endian), values
split over several VVRs (or GZIP CVVRs), optionally the whole file GZIP (CCR);
CDF 3, 2.6 or 2.5 (magic 0000FFFF, CDR release 5, otherwise the 2.6 layout),
row- or column-major, and a variable may name another compression in its CPR.
Reader: v3, zVariables, VVR/CVVR/nested VXR, whole-file GZIP, both encodings,
global and variable attributes.
"""
import gzip
import struct
import zlib

TYPES = {  # code: (struct char, bytes)
    1: ("b", 1), 2: ("h", 2), 4: ("i", 4), 8: ("q", 8), 11: ("B", 1), 12: ("H", 2), 14: ("I", 4),
    21: ("f", 4), 22: ("d", 8), 31: ("d", 8), 33: ("q", 8), 41: ("b", 1), 44: ("f", 4), 45: ("d", 8),
    51: ("c", 1), 52: ("c", 1),
}
CDF_UINT1, CDF_INT4, CDF_DOUBLE, CDF_CHAR = 11, 4, 45, 51


def _name(s, n=256):
    b = s.encode()
    return b + b"\0" * (n - len(b))


class Writer:
    """Builds a whole file in memory: write(path)."""

    def __init__(self, big_endian=False, cvvr_level=0, whole_file_gzip=False, block_records=1000, version=3,
                 row_major=True):
        """version 2: a CDF 2.6 file (4-byte offsets and sizes, 64-byte names; CDF.md s.1); 2.5: the same
        records behind the pre-2.6 magic 0000FFFF with CDR release 5 (as NASA's library wrote until 2.6).
        row_major False: CDR flags bit 0 clear; the records given to var() are then in column-major order."""
        self.v = 2 if version in (2, 2.5) else 3
        self.v25 = version == 2.5
        self.row_major = row_major
        self.O = "q" if version == 3 else "i"  # offset fields
        self.H = 12 if version == 3 else 8     # record header
        self.N = 256 if version == 3 else 64   # name length
        self.big = big_endian
        self.level = cvvr_level
        self.whole = whole_file_gzip
        self.block = block_records
        self.vars = []   # dict(name, type, dims, values: list of records (flat lists))
        self.gattrs = []  # (name, [str])
        self.vattrs = {}  # attr -> [(var index, type, values)]

    def var(self, name, typ, dims, records, record_varying=True, cpr_type=None):
        """cpr_type: this variable compressed by that CPR cType (1 RLE, 2 HUFF, ...); its values stay in
        plain VVRs, since a reader that does not decode the type has to refuse it from the CPR alone."""
        self.vars.append(dict(name=name, type=typ, dims=list(dims), records=records, rv=record_varying,
                              cpr=cpr_type))
        return len(self.vars) - 1

    def gattr(self, name, text):
        self.gattrs.append((name, [text]))

    def vattr(self, attr, var, typ, values):
        self.vattrs.setdefault(attr, []).append((var, typ, values))

    def _values(self, typ, vals):
        ch, _ = TYPES[typ]
        if typ in (51, 52):
            return b"".join(v.encode() if isinstance(v, str) else v for v in vals)
        return struct.pack((">" if self.big else "<") + ch * len(vals), *vals)

    def _rec(self, typ, body):
        return struct.pack(">" + self.O + "i", self.H + len(body), typ) + body

    def _p(self, fmt, *vals):
        """Big-endian fields; 'O' is an offset (8 bytes in v3, 4 in v2.6)."""
        return struct.pack(">" + fmt.replace("O", self.O), *vals)

    def build(self):
        magic = b"\xcd\xf3\x00\x01" if self.v == 3 else b"\x00\x00\xff\xff" if self.v25 else b"\xcd\xf2\x60\x02"
        out = bytearray(magic + b"\x00\x00\xff\xff")
        gdr_size = self.H + (4 * 8 + 4 * 5 + 8 + 12 if self.v == 3 else 4 * 4 + 4 * 5 + 4 + 12)
        cdr_size = self.H + (8 if self.v == 3 else 4) + 36 + 256
        release = 9 if self.v == 3 else 5 if self.v25 else 6
        flags = 3 if self.row_major else 2  # bit 1 single-file; bit 0 row-major
        cdr = self._p("Oiiiiiiiii", 8 + cdr_size, self.v, release, 1 if self.big else 6, flags, 0, 0,
                      0, 2, -1) + _name("test")
        out += self._rec(1, cdr)
        gdr_at = len(out)
        out += b"\0" * gdr_size
        layout = []  # per variable: (vxr offset, vdr bytes later)
        for v in self.vars:
            entries = []
            recs = v["records"]
            for first in range(0, len(recs), self.block):
                chunk = recs[first:first + self.block]
                data = b"".join(self._values(v["type"], r) for r in chunk)
                at = len(out)
                if self.level:
                    z = gzip.compress(data, self.level)
                    out += self._rec(13, self._p("iO", 0, len(z)) + z)
                else:
                    out += self._rec(7, data)
                entries.append((first, first + len(chunk) - 1, at))
            vxr_at = 0
            # Two VXRs chained when there are several blocks: the chain is read too.
            halves = [entries[: len(entries) // 2], entries[len(entries) // 2:]] if len(entries) > 1 else [entries]
            nxt = 0
            for part in reversed([h for h in halves if h]):
                n = len(part)
                body = self._p("Oii", nxt, n, n)
                body += b"".join(struct.pack(">i", e[0]) for e in part)
                body += b"".join(struct.pack(">i", e[1]) for e in part)
                body += b"".join(self._p("O", e[2]) for e in part)
                nxt = len(out)
                out += self._rec(6, body)
            vxr_at = nxt
            cpr_at = -1
            if self.level or v["cpr"] is not None:
                cpr_at = len(out)
                ctype = 5 if v["cpr"] is None else v["cpr"]
                out += self._rec(11, struct.pack(">iiii", ctype, 0, 1, self.level if ctype == 5 else 0))
            layout.append((vxr_at, cpr_at))
        vdr0 = len(out)
        fixed = len(self._p("OiiOOiiiiiiiOi", *([0] * 14))) + self.H + self.N + 4
        sizes = [fixed + 8 * len(v["dims"]) for v in self.vars]
        for i, v in enumerate(self.vars):
            at = len(out)
            nxt = at + sizes[i] if i + 1 < len(self.vars) else 0
            flags = (1 if v["rv"] else 0) | (4 if self.level or v["cpr"] is not None else 0)
            nelem = len(v["records"][0][0]) if v["type"] == 51 and v["records"] else 1
            body = self._p("OiiOOiiiiiiiOi", nxt, v["type"], len(v["records"]) - 1, layout[i][0], layout[i][0],
                               flags, 0, 0, -1, -1, nelem, i, layout[i][1], 0)
            body += _name(v["name"], self.N) + struct.pack(">i", len(v["dims"]))
            body += b"".join(struct.pack(">i", d) for d in v["dims"]) + struct.pack(">i", -1) * len(v["dims"])
            out += self._rec(8, body)
        adr0 = len(out) if (self.gattrs or self.vattrs) else 0
        attrs = [(n, True, [(k, CDF_CHAR, t) for k, t in enumerate(e)]) for n, e in self.gattrs]
        attrs += [(n, False, e) for n, e in self.vattrs.items()]
        for k, (name, glob, entries) in enumerate(attrs):
            blobs = []
            for num, typ, val in entries:
                data = val.encode() if typ == CDF_CHAR else self._values(typ, val)
                ne = len(data) if typ == CDF_CHAR else len(val)
                blobs.append((num, typ, ne, data))
            ehead = self.H + len(self._p("Oiiiiiiiii", *([0] * 10)))
            adr_size = self.H + len(self._p("OOiiiiiOiii", *([0] * 11))) + self.N
            esize = sum(ehead + len(b[3]) for b in blobs)
            at = len(out)
            nxt = at + adr_size + esize if k + 1 < len(attrs) else 0
            head = at + adr_size if blobs else 0
            mx = max([b[0] for b in blobs], default=-1)
            body = self._p("OOiiiiiOiii", nxt, head if glob else 0, 1 if glob else 2, k,
                               len(blobs) if glob else 0, mx if glob else -1, 0, 0 if glob else head,
                               0 if glob else len(blobs), -1 if glob else mx, -1) + _name(name, self.N)
            out += self._rec(4, body)
            for j, (num, typ, ne, data) in enumerate(blobs):
                here = len(out)
                nxt_e = here + ehead + len(data) if j + 1 < len(blobs) else 0
                out += self._rec(5 if glob else 9,
                                 self._p("Oiiiiiiiii", nxt_e, k, typ, num, ne, 1, 0, 0, -1, -1) + data)
        gdr = self._rec(2, self._p("OOOOiiiiiOiii", 0, vdr0, adr0, len(out), 0, len(attrs), -1, 0,
                                   len(self.vars), 0, 0, 20170101 if self.v == 3 else 0, -1))
        assert len(gdr) == gdr_size
        out[gdr_at:gdr_at + gdr_size] = gdr
        if not self.whole:
            return bytes(out)
        z = gzip.compress(bytes(out[8:]), 6)
        ccr = self._p("OOi", 0, len(out) - 8, 0) + z
        ccr_size = self.H + len(ccr)
        cpr_at = 8 + ccr_size
        f = bytearray(magic + b"\xcc\xcc\x00\x01")
        f += self._rec(10, self._p("OOi", cpr_at, len(out) - 8, 0) + z)
        f += self._rec(11, struct.pack(">iiii", 5, 0, 1, 6))
        return bytes(f)

    def write(self, path):
        with open(path, "wb") as f:
            f.write(self.build())


class Reader:
    """Reads a v3 file: variables(), values(name) (flat list), attributes."""

    def __init__(self, path):
        with open(path, "rb") as f:
            b = f.read()
        assert b[:4] == b"\xcd\xf3\x00\x01", "not a CDF v3 file"
        if b[4:8] == b"\xcc\xcc\x00\x01":
            size, = struct.unpack(">q", b[8:16])
            b = b[:4] + b"\x00\x00\xff\xff" + zlib.decompress(b[40:8 + size], 16 + zlib.MAX_WBITS)
        self.b = b
        enc, = struct.unpack(">i", b[8 + 28:8 + 32])
        self.e = ">" if enc in (1, 2, 5, 7, 9, 11, 12) else "<"
        gdr, = struct.unpack(">q", b[20:28])
        zhead, ahead = struct.unpack(">qq", b[gdr + 20:gdr + 36])
        nattr, = struct.unpack(">i", b[gdr + 48:gdr + 52])
        nz, = struct.unpack(">i", b[gdr + 60:gdr + 64])
        self.vars, at = {}, zhead
        for _ in range(nz):
            nxt, typ, maxrec, vxr = struct.unpack(">qiiq", b[at + 12:at + 36])
            flags, = struct.unpack(">i", b[at + 44:at + 48])
            nelem, num = struct.unpack(">ii", b[at + 64:at + 72])
            name = b[at + 84:at + 340].split(b"\0")[0].decode()
            nd, = struct.unpack(">i", b[at + 340:at + 344])
            dims = list(struct.unpack(">" + "i" * nd, b[at + 344:at + 344 + 4 * nd]))
            self.vars[name] = dict(type=typ, records=maxrec + 1, vxr=vxr, rv=bool(flags & 1), nelem=nelem, num=num,
                                   dims=dims)
            at = nxt
        self.gattrs, self.vattrs, at = {}, {}, ahead
        for _ in range(nattr):
            nxt, grhead, scope, num, ngr, _, _, zh, nze = struct.unpack(">qqiiiiiqi", b[at + 12:at + 60])
            name = b[at + 68:at + 324].split(b"\0")[0].decode()
            ents = {}
            for head, count in ((grhead, ngr), (zh, nze)):
                e = head
                for _ in range(count):
                    enxt, _, typ, enum, ne = struct.unpack(">qiiii", b[e + 12:e + 36])
                    ents[enum] = self._decode(typ, ne, b[e + 56:e + 56 + ne * TYPES[typ][1]])
                    e = enxt
            (self.gattrs if scope == 1 else self.vattrs)[name] = ents
            at = nxt

    def _decode(self, typ, n, data):
        if typ in (51, 52):
            return data.rstrip(b"\0").decode()
        return list(struct.unpack(self.e + TYPES[typ][0] * n, data))

    def _blocks(self, at):
        b = self.b
        while at:
            nxt, n, used = struct.unpack(">qii", b[at + 12:at + 28])
            firsts = struct.unpack(">" + "i" * n, b[at + 28:at + 28 + 4 * n])
            lasts = struct.unpack(">" + "i" * n, b[at + 28 + 4 * n:at + 28 + 8 * n])
            offs = struct.unpack(">" + "q" * n, b[at + 28 + 8 * n:at + 28 + 16 * n])
            for i in range(used):
                typ, = struct.unpack(">i", b[offs[i] + 8:offs[i] + 12])
                if typ == 6:
                    yield from self._blocks(offs[i])
                    continue
                yield firsts[i], lasts[i], offs[i], typ
            at = nxt

    def values(self, name):
        """Flat list of every element of every record (CHAR: one string per value)."""
        v = self.vars[name]
        ch, w = TYPES[v["type"]]
        per = v["nelem"]
        for d in v["dims"]:
            per *= d
        data = bytearray()
        for first, last, off, typ in sorted(self._blocks(v["vxr"])):
            size, = struct.unpack(">q", self.b[off:off + 8])
            if typ == 7:
                data += self.b[off + 12:off + size]
            else:
                csize, = struct.unpack(">q", self.b[off + 16:off + 24])
                data += zlib.decompress(self.b[off + 24:off + 24 + csize], 16 + zlib.MAX_WBITS)
        if v["type"] in (51, 52):
            s = data.decode()
            return [s[i:i + v["nelem"]] for i in range(0, len(s), v["nelem"])]
        return list(struct.unpack(self.e + ch * (len(data) // w), bytes(data)))
