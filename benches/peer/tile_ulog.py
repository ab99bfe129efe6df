#!/usr/bin/env python3
"""Writes a long ULog for the read timing: the data section of LOG repeated COPIES times,
every data message's timestamp (the first field of each PX4 topic) moved on by the log's
span per copy, so time keeps running. The header and definitions are written once, as are
the subscriptions (A messages); logged strings, syncs and dropouts are kept in the first
copy only.

Usage: tile_ulog.py LOG.ulg COPIES > OUT.ulg
"""
import struct
import sys

HEADER = 16
MESSAGE_HEADER = 3


def messages(data, start):
    """(offset, type, whole message bytes) of every message from `start` on."""
    i = start
    while i + MESSAGE_HEADER <= len(data):
        size, kind = struct.unpack_from("<HB", data, i)
        end = i + MESSAGE_HEADER + size
        if end > len(data):
            break
        yield i, chr(kind), data[i:end]
        i = end


def main():
    data = open(sys.argv[1], "rb").read()
    copies = int(sys.argv[2])
    # The data section starts at the first subscription.
    first_add = next(i for i, k, _ in messages(data, HEADER) if k == "A")
    stamps = [
        struct.unpack_from("<Q", m, MESSAGE_HEADER + 2)[0]
        for _, k, m in messages(data, first_add)
        if k == "D"
    ]
    span = max(stamps) - min(stamps) + 1
    out = sys.stdout.buffer
    out.write(data[:first_add])
    for c in range(copies):
        for _, kind, m in messages(data, first_add):
            if kind == "D":
                m = bytearray(m)
                t = struct.unpack_from("<Q", m, MESSAGE_HEADER + 2)[0]
                struct.pack_into("<Q", m, MESSAGE_HEADER + 2, t + c * span)
                out.write(m)
            elif c == 0:
                out.write(m)


if __name__ == "__main__":
    main()
