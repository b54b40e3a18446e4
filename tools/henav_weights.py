#!/usr/bin/env python3
"""Writer and reader of the henav weight file (.hnw), format v1.0.

Only the standard library and numpy. The byte layout is in docs/weights-format.md; this module
and the C++ reader (include/henav/ssc/weights.hpp) implement the same rules.

    import numpy as np, henav_weights as hw
    hw.write("tiny.hnw", {"conv.weight": np.zeros((16, 1, 7, 7, 7), np.float32)},
             {"henav.arch": "lbscnet", "henav.voxel_size": [0.2, 0.2, 0.2]})
    tensors, metadata = hw.read("tiny.hnw")

Metadata values map to the file's value types as follows: bool and non-negative int -> u64,
negative int -> i64, float -> f64, str -> string, a list/tuple/1-D array of those -> the array
type (ints -> u64[] unless one is negative -> i64[]; any float -> f64[]; all str -> string[];
an empty list -> u64[]). Wrap a value in Typed("i64", 3) to choose the type yourself.

Command line:
    henav_weights.py info FILE            print header, metadata and tensor table
    henav_weights.py pack IN.npz OUT.hnw [--meta META.json]
"""

import json
import struct
import sys
import zlib

import numpy as np

MAGIC = b"\x89HNW\r\n\x1a\n"
FORMAT_MAJOR = 1
FORMAT_MINOR = 0
HEADER_SIZE = 64
ALIGNMENT = 64
BYTE_ORDER_MARK = 0xFEFF
EXPORTER = "henav_weights.py 1.0"

MAX_HEADER_BYTES = 4096
MAX_METADATA_BYTES = 16 << 20
MAX_TABLE_BYTES = 64 << 20
MAX_METADATA_ENTRIES = 65536
MAX_TENSORS = 65536
MAX_NAME_BYTES = 255
MAX_STRING_BYTES = 1 << 20
MAX_ARRAY_ELEMENTS = 1 << 20
MAX_RANK = 8

# dtype code -> (name, numpy little-endian dtype). bf16 has no numpy dtype: its bits travel as
# uint16 inside a BFloat16 wrapper.
DTYPES = {
    1: ("f32", np.dtype("<f4")),
    2: ("f16", np.dtype("<f2")),
    3: ("bf16", np.dtype("<u2")),
    4: ("f64", np.dtype("<f8")),
    5: ("i8", np.dtype("i1")),
    6: ("u8", np.dtype("u1")),
    7: ("i16", np.dtype("<i2")),
    8: ("i32", np.dtype("<i4")),
    9: ("i64", np.dtype("<i8")),
}
_CODE_OF_KIND = {np.dtype(d).str[1:]: code for code, (name, d) in DTYPES.items() if name != "bf16"}

META_TYPES = {1: "u64", 2: "i64", 3: "f64", 4: "string", 5: "u64[]", 6: "i64[]", 7: "f64[]", 8: "string[]"}
_META_CODE = {name: code for code, name in META_TYPES.items()}


class FormatError(Exception):
    """A file that breaks a rule of docs/weights-format.md. `code` is the C++ ErrorCode name."""

    def __init__(self, code, message, offset=None):
        super().__init__(f"{code}: {message}" + ("" if offset is None else f" (byte {offset})"))
        self.code = code
        self.offset = offset


class BFloat16:
    """A bf16 tensor: `bits` holds the raw uint16 patterns."""

    def __init__(self, bits):
        self.bits = np.ascontiguousarray(bits, dtype="<u2")

    @staticmethod
    def from_float32(values):
        """Round to nearest even, as PyTorch does."""
        f = np.ascontiguousarray(values, dtype="<f4")
        u = f.view("<u4").astype(np.uint64)
        rounded = (u + 0x7FFF + ((u >> 16) & 1)) >> 16
        nan = np.isnan(f)
        rounded = np.where(nan, 0x7FC0, rounded)
        return BFloat16(rounded.astype("<u2"))

    def to_float32(self):
        return (self.bits.astype("<u4") << 16).view("<f4")

    @property
    def shape(self):
        return self.bits.shape


class Typed:
    """A metadata value with an explicit type: one of u64, i64, f64, string, u64[], i64[], f64[], string[]."""

    def __init__(self, type_name, value):
        if type_name not in _META_CODE:
            raise ValueError(f"unknown metadata type {type_name!r}; use one of {sorted(_META_CODE)}")
        self.type_name = type_name
        self.value = value


def _align(n):
    return (n + ALIGNMENT - 1) // ALIGNMENT * ALIGNMENT


def _name_bytes(name, what):
    if not isinstance(name, str):
        raise TypeError(f"{what} must be str, got {type(name).__name__}")
    b = name.encode("utf-8")
    if not 1 <= len(b) <= MAX_NAME_BYTES:
        raise ValueError(f"{what} {name!r} must be 1..{MAX_NAME_BYTES} bytes of UTF-8, is {len(b)}")
    return b


def _infer_meta_type(value):
    if isinstance(value, Typed):
        return value.type_name, value.value
    if isinstance(value, (bool, np.bool_)):
        return "u64", int(value)
    if isinstance(value, (int, np.integer)):
        return ("u64" if value >= 0 else "i64"), int(value)
    if isinstance(value, (float, np.floating)):
        return "f64", float(value)
    if isinstance(value, str):
        return "string", value
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise ValueError("metadata arrays must be 1-D")
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        items = list(value)
        if all(isinstance(x, str) for x in items) and items:
            return "string[]", items
        if all(isinstance(x, (bool, int, np.integer)) for x in items):
            return ("i64[]" if any(x < 0 for x in items) else "u64[]"), [int(x) for x in items]
        if all(isinstance(x, (bool, int, float, np.integer, np.floating)) for x in items):
            return "f64[]", [float(x) for x in items]
    raise TypeError(f"cannot store metadata value {value!r} of type {type(value).__name__}")


def _encode_string(s):
    b = s.encode("utf-8")
    if len(b) > MAX_STRING_BYTES:
        raise ValueError(f"metadata string of {len(b)} bytes is above the limit of {MAX_STRING_BYTES}")
    return struct.pack("<I", len(b)) + b


def _encode_meta_value(type_name, value):
    if type_name == "u64":
        return struct.pack("<Q", value)
    if type_name == "i64":
        return struct.pack("<q", value)
    if type_name == "f64":
        return struct.pack("<d", value)
    if type_name == "string":
        return _encode_string(value)
    items = list(value)
    if len(items) > MAX_ARRAY_ELEMENTS:
        raise ValueError(f"metadata array of {len(items)} elements is above the limit of {MAX_ARRAY_ELEMENTS}")
    head = struct.pack("<Q", len(items))
    if type_name == "u64[]":
        return head + struct.pack(f"<{len(items)}Q", *items)
    if type_name == "i64[]":
        return head + struct.pack(f"<{len(items)}q", *items)
    if type_name == "f64[]":
        return head + struct.pack(f"<{len(items)}d", *items)
    return head + b"".join(_encode_string(s) for s in items)


def _tensor_code_and_bytes(name, value):
    if isinstance(value, BFloat16):
        code, arr = 3, value.bits
    else:
        arr = np.asarray(value)
        kind = f"{arr.dtype.kind}{arr.dtype.itemsize}"
        if kind not in _CODE_OF_KIND:
            raise TypeError(f"tensor {name!r}: dtype {arr.dtype} cannot be stored (use f32, f16, f64, i8, u8, i16, i32, i64 or BFloat16)")
        code = _CODE_OF_KIND[kind]
    if arr.ndim > MAX_RANK:
        raise ValueError(f"tensor {name!r}: rank {arr.ndim} is above the limit of {MAX_RANK}")
    if arr.size == 0:
        raise ValueError(f"tensor {name!r}: format v1 holds no empty tensors (shape {arr.shape})")
    data = np.ascontiguousarray(arr, dtype=DTYPES[code][1]).tobytes()
    return code, tuple(int(d) for d in arr.shape), data


def encode(tensors, metadata):
    """Returns the bytes of a weight file holding `tensors` (name -> array) and `metadata`."""
    meta = bytearray(struct.pack("<Q", len(metadata)))
    for key, value in metadata.items():
        kb = _name_bytes(key, "metadata key")
        type_name, v = _infer_meta_type(value)
        meta += struct.pack("<H", len(kb)) + kb + struct.pack("<B", _META_CODE[type_name]) + _encode_meta_value(type_name, v)

    table = bytearray(struct.pack("<Q", len(tensors)))
    blobs = []
    offset = 0
    for name, value in tensors.items():
        nb = _name_bytes(name, "tensor name")
        code, shape, data = _tensor_code_and_bytes(name, value)
        offset = _align(offset)
        table += struct.pack("<H", len(nb)) + nb
        table += struct.pack("<BBBBI", code, len(shape), 0, 1, zlib.crc32(data) & 0xFFFFFFFF)
        table += struct.pack(f"<{len(shape)}Q", *shape) + struct.pack("<QQ", offset, len(data))
        blobs.append((offset, data))
        offset += len(data)
    if len(meta) > MAX_METADATA_BYTES:
        raise ValueError(f"metadata of {len(meta)} bytes is above the limit of {MAX_METADATA_BYTES}")
    if len(table) > MAX_TABLE_BYTES:
        raise ValueError(f"tensor table of {len(table)} bytes is above the limit of {MAX_TABLE_BYTES}")

    table_offset = HEADER_SIZE + len(meta)
    data_offset = _align(table_offset + len(table))
    data = bytearray(_align(offset))
    for off, blob in blobs:
        data[off:off + len(blob)] = blob
    file_size = data_offset + len(data)
    tables = bytes(meta) + bytes(table)
    header = MAGIC + struct.pack(
        "<HHHHQQQQQII", FORMAT_MAJOR, FORMAT_MINOR, BYTE_ORDER_MARK, HEADER_SIZE, len(meta), table_offset,
        len(table), data_offset, file_size, zlib.crc32(tables) & 0xFFFFFFFF, 0)
    assert len(header) == HEADER_SIZE
    return header + tables + bytes(data_offset - table_offset - len(table)) + bytes(data)


def write(path, tensors, metadata):
    """Writes `tensors` (dict name -> numpy array or BFloat16) and `metadata` (dict) to `path`."""
    blob = encode(tensors, metadata)
    with open(path, "wb") as f:
        f.write(blob)
    return len(blob)


class WeightFile:
    """A parsed file: header (dict), metadata (dict key -> value), meta_types (key -> type name),
    tensors (dict name -> numpy array or BFloat16, in file order), records (list of dicts)."""

    def __init__(self, header, metadata, meta_types, tensors, records):
        self.header = header
        self.metadata = metadata
        self.meta_types = meta_types
        self.tensors = tensors
        self.records = records


class _Cursor:
    def __init__(self, buf, base, section):
        self.buf, self.base, self.section, self.pos = buf, base, section, 0

    def remaining(self):
        return len(self.buf) - self.pos

    def at(self):
        return self.base + self.pos

    def take(self, n, inside):
        if n > self.remaining():
            raise FormatError("Truncated", f"the {self.section} section ends inside {inside}", self.at())
        b = self.buf[self.pos:self.pos + n]
        self.pos += n
        return b

    def unpack(self, fmt, inside):
        return struct.unpack(fmt, self.take(struct.calcsize(fmt), inside))

    def count(self, limit, min_item, items):
        at = self.at()
        (n,) = self.unpack("<Q", f"the count of {items}")
        if n > limit:
            raise FormatError("LimitExceeded", f"{n} {items}, the limit is {limit}", at)
        if n > self.remaining() // min_item:
            raise FormatError("LimitExceeded", f"{n} {items} cannot fit in the {self.remaining()} bytes left", at)
        return n

    def name(self, kind):
        at = self.at()
        (n,) = self.unpack("<H", f"a {kind} length")
        if n == 0:
            raise FormatError("ParseError", f"empty {kind}", at)
        if n > MAX_NAME_BYTES:
            raise FormatError("LimitExceeded", f"{kind} of {n} bytes, the limit is {MAX_NAME_BYTES}", at)
        try:
            return self.take(n, f"a {kind}").decode("utf-8")
        except UnicodeDecodeError:
            raise FormatError("ParseError", f"{kind} is not valid UTF-8", at + 2) from None

    def string(self):
        at = self.at()
        (n,) = self.unpack("<I", "a string length")
        if n > MAX_STRING_BYTES or n > self.remaining():
            raise FormatError("LimitExceeded", f"string of {n} bytes", at)
        try:
            return self.take(n, "a string").decode("utf-8")
        except UnicodeDecodeError:
            raise FormatError("ParseError", "string value is not valid UTF-8", at + 4) from None


def decode(blob, verify_checksums=True):
    """Parses and validates the bytes of a weight file; raises FormatError naming the rule broken."""
    blob = bytes(blob)
    n = len(blob)
    for i in range(min(n, len(MAGIC))):
        if blob[i] != MAGIC[i]:
            raise FormatError("BadMagic", "not a henav weight file", i)
    if n < HEADER_SIZE:
        raise FormatError("Truncated", f"file is {n} bytes, shorter than the header", n)
    (major, minor, mark, header_size, meta_size, table_offset, table_size, data_offset, file_size, table_crc,
     reserved) = struct.unpack_from("<HHHHQQQQQII", blob, 8)
    if mark != BYTE_ORDER_MARK:
        raise FormatError("ByteOrder", f"bad byte-order mark {mark:#x}", 12)
    if major != FORMAT_MAJOR:
        raise FormatError("UnsupportedVersion", f"file format v{major}.{minor}, this reader supports <= v{FORMAT_MAJOR}", 8)
    if reserved != 0:
        raise FormatError("UnsupportedVersion", "reserved header bytes 60..63 are not zero", 60)
    if header_size > MAX_HEADER_BYTES:
        raise FormatError("LimitExceeded", f"header size {header_size}", 14)
    if header_size < HEADER_SIZE or header_size % 8:
        raise FormatError("BadOffset", f"header size {header_size}", 14)
    if n < file_size:
        raise FormatError("Truncated", f"file is {n} bytes but its header records {file_size}", n)
    if n > file_size:
        raise FormatError("BadOffset", f"file is {n} bytes but its header records {file_size}", 48)
    if meta_size > MAX_METADATA_BYTES:
        raise FormatError("LimitExceeded", f"metadata section of {meta_size} bytes", 16)
    if table_size > MAX_TABLE_BYTES:
        raise FormatError("LimitExceeded", f"tensor table of {table_size} bytes", 32)
    if table_offset != header_size + meta_size:
        raise FormatError("BadOffset", f"tensor table offset {table_offset}", 24)
    table_end = table_offset + table_size
    if data_offset != _align(table_end):
        raise FormatError("BadOffset", f"data offset {data_offset}", 40)
    if data_offset > file_size:
        raise FormatError("BadOffset", "data section starts past the end of the file", 40)
    tables = blob[header_size:table_end]
    if verify_checksums and zlib.crc32(tables) & 0xFFFFFFFF != table_crc:
        raise FormatError("ChecksumMismatch", "metadata and tensor table CRC32 mismatch", 56)
    if any(blob[table_end:data_offset]):
        raise FormatError("BadOffset", "non-zero padding byte after the tensor table", table_end)
    data_size = file_size - data_offset
    header = dict(version_major=major, version_minor=minor, header_size=header_size, metadata_offset=header_size,
                  metadata_size=meta_size, table_offset=table_offset, table_size=table_size,
                  data_offset=data_offset, data_size=data_size, file_size=file_size, table_crc32=table_crc)

    c = _Cursor(tables[:meta_size], header_size, "metadata")
    metadata, meta_types = {}, {}
    for _ in range(c.count(MAX_METADATA_ENTRIES, 8, "metadata entries")):
        at = c.at()
        key = c.name("metadata key")
        if key in metadata:
            raise FormatError("DuplicateName", f"metadata key {key!r} appears twice", at)
        type_at = c.at()
        (code,) = c.unpack("<B", "a value type")
        if code not in META_TYPES:
            raise FormatError("BadDType", f"unknown metadata value type {code}", type_at)
        t = META_TYPES[code]
        if t in ("u64", "i64", "f64"):
            (v,) = c.unpack({"u64": "<Q", "i64": "<q", "f64": "<d"}[t], "a value")
        elif t == "string":
            v = c.string()
        elif t == "string[]":
            v = [c.string() for _ in range(c.count(MAX_ARRAY_ELEMENTS, 4, "array elements"))]
        else:
            k = c.count(MAX_ARRAY_ELEMENTS, 8, "array elements")
            v = list(c.unpack("<" + str(k) + {"u64[]": "Q", "i64[]": "q", "f64[]": "d"}[t], "an array"))
        metadata[key], meta_types[key] = v, t
    if c.remaining():
        raise FormatError("BadOffset", f"{c.remaining()} unused bytes at the end of the metadata section", c.at())

    c = _Cursor(tables[meta_size:], table_offset, "tensor table")
    tensors, records = {}, []
    prev_end = 0
    for i in range(c.count(MAX_TENSORS, 27, "tensors")):
        at = c.at()
        name = c.name("tensor name")
        if name in tensors:
            raise FormatError("DuplicateName", f"tensor {name!r} appears twice", at)
        fixed_at = c.at()
        code, rank, layout, flags, crc = c.unpack("<BBBBI", "a tensor record")
        if code not in DTYPES:
            raise FormatError("BadDType", f"tensor {name!r}: unknown dtype code {code}", fixed_at)
        if rank > MAX_RANK:
            raise FormatError("LimitExceeded", f"tensor {name!r}: rank {rank}", fixed_at + 1)
        if layout != 0:
            raise FormatError("Unsupported", f"tensor {name!r}: layout tag {layout}", fixed_at + 2)
        if flags & ~1:
            raise FormatError("Unsupported", f"tensor {name!r}: unknown flag bits {flags:#x}", fixed_at + 3)
        shape = c.unpack(f"<{rank}Q", "a tensor shape")
        off_at = c.at()
        offset, byte_size = c.unpack("<QQ", "a tensor offset and size")
        elements = 1
        for d in shape:
            elements *= d
        need = elements * DTYPES[code][1].itemsize
        if need >= 1 << 64:
            raise FormatError("Overflow", f"tensor {name!r}: shape {list(shape)} overflows", off_at)
        if elements == 0:
            raise FormatError("ShapeMismatch", f"tensor {name!r}: empty shape {list(shape)}", off_at)
        if byte_size != need:
            raise FormatError("ShapeMismatch", f"tensor {name!r}: byte size {byte_size}, shape needs {need}", off_at + 8)
        if offset % ALIGNMENT:
            raise FormatError("BadOffset", f"tensor {name!r}: offset {offset} is not a multiple of 64", off_at)
        if offset + byte_size >= 1 << 64:
            raise FormatError("Overflow", f"tensor {name!r}: offset + size overflows", off_at)
        expected = 0 if i == 0 else _align(prev_end)
        if offset != expected:
            raise FormatError("BadOffset", f"tensor {name!r}: offset {offset}, expected {expected}", off_at)
        if offset + byte_size > data_size:
            raise FormatError("BadOffset", f"tensor {name!r} ends past the data section", off_at)
        start = data_offset + offset
        raw = blob[start:start + byte_size]
        if verify_checksums and flags & 1 and zlib.crc32(raw) & 0xFFFFFFFF != crc:
            raise FormatError("ChecksumMismatch", f"tensor {name!r}: data CRC32 mismatch", start)
        arr = np.frombuffer(raw, dtype=DTYPES[code][1]).reshape(shape).copy()
        tensors[name] = BFloat16(arr) if code == 3 else arr
        records.append(dict(name=name, dtype=DTYPES[code][0], shape=list(shape), offset=offset,
                            byte_size=byte_size, crc32=crc if flags & 1 else None))
        prev_end = offset + byte_size
    if c.remaining():
        raise FormatError("BadOffset", f"{c.remaining()} unused bytes at the end of the tensor table", c.at())
    if data_size != _align(prev_end):
        raise FormatError("BadOffset", f"data section holds {data_size} bytes, the tensors need {_align(prev_end)}",
                          data_offset + prev_end)
    ends = [r["offset"] + r["byte_size"] for r in records]
    nexts = [r["offset"] for r in records[1:]] + [data_size]
    for end, nxt, r in zip(ends, nexts, records):
        if any(blob[data_offset + end:data_offset + nxt]):
            raise FormatError("BadOffset", f"non-zero padding byte after tensor {r['name']!r}", data_offset + end)
    return WeightFile(header, metadata, meta_types, tensors, records)


def read_file(path, verify_checksums=True):
    with open(path, "rb") as f:
        return decode(f.read(), verify_checksums)


def read(path):
    """Returns (tensors, metadata) of a weight file, both dicts in file order."""
    wf = read_file(path)
    return wf.tensors, wf.metadata


def _info(path):
    wf = read_file(path)
    h = wf.header
    print(f"{path}: henav weight file v{h['version_major']}.{h['version_minor']}, {h['file_size']} bytes")
    for k in ("metadata_offset", "metadata_size", "table_offset", "table_size", "data_offset", "data_size"):
        print(f"  {k:16s} {h[k]}")
    print(f"metadata ({len(wf.metadata)}):")
    for k, v in wf.metadata.items():
        print(f"  {k} ({wf.meta_types[k]}) = {v!r}")
    print(f"tensors ({len(wf.records)}):")
    for r in wf.records:
        print(f"  {r['name']:40s} {r['dtype']:5s} {str(r['shape']):24s} @{r['offset']} {r['byte_size']} B")


def _pack(npz_path, out_path, meta_path):
    metadata = {}
    if meta_path:
        with open(meta_path, encoding="utf-8") as f:
            metadata = json.load(f)
    metadata.setdefault("henav.exporter", EXPORTER)
    with np.load(npz_path) as z:
        tensors = {k: z[k] for k in z.files}
    size = write(out_path, tensors, metadata)
    print(f"wrote {out_path}: {len(tensors)} tensors, {size} bytes")


def main(argv):
    import argparse

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    pi = sub.add_parser("info", help="print header, metadata and tensor table")
    pi.add_argument("file")
    pp = sub.add_parser("pack", help="write an .npz as a weight file")
    pp.add_argument("npz")
    pp.add_argument("out")
    pp.add_argument("--meta", help="JSON object of metadata")
    a = p.parse_args(argv)
    try:
        if a.cmd == "info":
            _info(a.file)
        else:
            _pack(a.npz, a.out, a.meta)
    except FormatError as e:
        print(f"henav_weights: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
