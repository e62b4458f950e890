#!/usr/bin/env python3
"""Writes the hand-made corrupt checkpoints of fuzz/corpus/checkpoint_fuzzer/ (regression-crafted-*).

Each one is fuzz/corpus/checkpoint_fuzzer/tiny-mtp.mmst with one size inside it changed so that
LibTorch 1.13 alone would allocate gigabytes before noticing; where the change is inside a record,
the record's CRC-32 is recomputed, so that only the bounds walk of model/checkpoint/archive_check.h can refuse
it. tests/baselines_test.cc loads each through `mmst info` and bounds the peak RSS.

Usage: fuzz/make_checkpoint_regressions.py [OUT_DIR]   (default: fuzz/corpus/checkpoint_fuzzer)
"""
import os
import pickletools
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.join(HERE, "corpus", "checkpoint_fuzzer", "tiny-mtp.mmst")


def central_entries(buf):
    """(name, central header offset, local header offset) of every entry, from the EOCD."""
    end = buf.rindex(b"PK\x05\x06")
    count, _, dir_at = struct.unpack_from("<HII", buf, end + 10)
    at, out = dir_at, []
    for _ in range(count):
        name_len, extra_len, comment_len = struct.unpack_from("<HHH", buf, at + 28)
        local = struct.unpack_from("<I", buf, at + 42)[0]
        out.append((buf[at + 46:at + 46 + name_len].decode(), at, local))
        at += 46 + name_len + extra_len + comment_len
    return out


def record(buf, suffix):
    for name, central, local in central_entries(buf):
        if name.endswith(suffix):
            name_len, extra_len = struct.unpack_from("<HH", buf, local + 26)
            size = struct.unpack_from("<I", buf, central + 24)[0]
            return central, local, local + 30 + name_len + extra_len, size
    raise SystemExit(f"no record ending in {suffix}")


def set_crc(buf, central, local, data_at, size):
    crc = zlib.crc32(bytes(buf[data_at:data_at + size])) & 0xFFFFFFFF
    struct.pack_into("<I", buf, central + 16, crc)
    struct.pack_into("<I", buf, local + 14, crc)


def first_op(pkl, name):
    """Byte offset of the first opcode called `name` (pickletools' names) in a pickle."""
    for op, _, pos in pickletools.genops(pkl):
        if op.name == name:
            return pos
    raise SystemExit(f"no {name} in the pickle")


def huge_string(buf):
    """A BINUNICODE in data.pkl declaring 0xfffffff0 bytes (LibTorch reserves and fills it)."""
    central, local, data_at, size = record(buf, "/data.pkl")
    at = first_op(bytes(buf[data_at:data_at + size]), "BINUNICODE")
    struct.pack_into("<I", buf, data_at + at + 1, 0xFFFFFFF0)
    set_crc(buf, central, local, data_at, size)


def huge_memo(buf):
    """A LONG_BINPUT in data.pkl with memo index 250,000,000 (4 GB of empty slots)."""
    central, local, data_at, size = record(buf, "/data.pkl")
    at = first_op(bytes(buf[data_at:data_at + size]), "LONG_BINPUT")
    struct.pack_into("<I", buf, data_at + at + 1, 250_000_000)
    set_crc(buf, central, local, data_at, size)


def huge_entry(buf):
    """data.pkl's central directory declaring 0xf0000000 bytes (LibTorch allocates that first)."""
    central, _, _, _ = record(buf, "/data.pkl")
    struct.pack_into("<II", buf, central + 20, 0xF0000000, 0xF0000000)


def huge_deflated(buf):
    """The deflated code record declaring 0xf0000000 bytes after inflation."""
    central, _, _, _ = record(buf, "/code/__torch__.py")
    struct.pack_into("<I", buf, central + 24, 0xF0000000)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(SOURCE)
    base = open(SOURCE, "rb").read()
    for name, make in [("string", huge_string), ("memo", huge_memo), ("zip-entry", huge_entry),
                       ("deflated", huge_deflated)]:
        buf = bytearray(base)
        make(buf)
        path = os.path.join(out, f"regression-crafted-{name}")
        with open(path, "wb") as f:
            f.write(buf)
        print(path)


if __name__ == "__main__":
    main()
