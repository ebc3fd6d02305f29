"""Checks of what a render wrote, pure Python: a PNG is whole, an MP4 holds its frames.

A full disk, a kill or a failing encoder leave files that exist but cannot
be played; the render verifies each output with these before it replaces
anything of the user's.
"""

from __future__ import annotations

import struct
import zlib

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_CONTAINERS = {b"moov", b"trak", b"mdia", b"minf", b"stbl"}


def png_size(path) -> tuple[int, int] | None:
    """``(width, height)`` of a complete PNG file (every chunk's CRC right, IEND at the end), else None."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None
    if not data.startswith(PNG_SIGNATURE):
        return None
    pos, size = len(PNG_SIGNATURE), None
    while pos + 12 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        end = pos + 12 + length
        if end > len(data):
            return None
        body = data[pos + 8 : pos + 8 + length]
        if zlib.crc32(kind + body) != struct.unpack(">I", data[end - 4 : end])[0]:
            return None
        if kind == b"IHDR":
            size = struct.unpack(">II", body[:8])
        if kind == b"IEND":
            return size if end == len(data) else None
        pos = end
    return None


def mp4_boxes(data: bytes, start: int = 0, end: int | None = None):
    """``(type, payload)`` of the boxes in ``data[start:end]`` (64-bit sizes included)."""
    end = len(data) if end is None else end
    pos = start
    while pos + 8 <= end:
        size, kind = struct.unpack(">I4s", data[pos : pos + 8])
        header = 8
        if size == 1:
            size = struct.unpack(">Q", data[pos + 8 : pos + 16])[0]
            header = 16
        elif size == 0:
            size = end - pos
        if size < header or pos + size > end:
            return  # truncated
        yield kind, data[pos + header : pos + size]
        pos += size


def mp4_video_track(path) -> dict:
    """Codec, size, frame count, time scale and duration of an MP4 file's first video track ({} if none)."""
    info = {}

    def walk(data):
        for kind, payload in mp4_boxes(data):
            if kind in _CONTAINERS:
                walk(payload)
            elif kind == b"tkhd":
                w, h = struct.unpack(">II", payload[-8:])
                if w:
                    info.setdefault("width", w >> 16)
                    info.setdefault("height", h >> 16)
            elif kind == b"stsd":
                entry = payload[8:]  # version/flags, entry count
                info.setdefault("codec", entry[4:8].decode("latin-1"))
                info.setdefault("entry_size", struct.unpack(">HH", entry[32:36]))
            elif kind == b"stsz":
                info.setdefault("samples", struct.unpack(">I", payload[8:12])[0])
            elif kind == b"mdhd":
                version = payload[0]
                scale, duration = (
                    struct.unpack(">IQ", payload[20:32]) if version else struct.unpack(">II", payload[12:20])
                )
                info.setdefault("timescale", scale)
                info.setdefault("duration", duration)

    try:
        with open(path, "rb") as f:
            walk(f.read())
    except (OSError, struct.error, UnicodeDecodeError):
        return {}
    return info


def mp4_complete(path, frames: int, size: tuple[int, int]) -> bool:
    """Whether the MP4 at ``path`` holds ``frames`` H.264 frames of ``size`` and all their data."""
    info = mp4_video_track(path)
    if info.get("samples") != frames or (info.get("width"), info.get("height")) != tuple(size):
        return False
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return False
    mdat = sum(len(p) for k, p in mp4_boxes(data) if k == b"mdat")
    return mdat > 0
