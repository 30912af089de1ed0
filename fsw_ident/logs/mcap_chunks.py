"""The chunks of an MCAP file decompressed and their CRCs compared, several at a time (zstd ones
and the CRCs in parallel threads), and the batches of chunks a reading takes in turn.

May import: numpy, ``zstandard``, ``lz4``, :mod:`fsw_ident.logs.mcap_records`.
"""

from __future__ import annotations

import os
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from fsw_ident.logs.mcap_records import _File

_BATCH_CHUNKS = 32                        # chunks decompressed together, at least
_BATCH_BYTES = 32 << 20                   # and more small ones, up to this many bytes


def _decompress(file: _File, starts: list[int]) -> list[np.ndarray]:
    """The records of several chunks; zstd ones are decompressed in parallel threads."""
    payloads = [file.chunk_payload(start) for start in starts]
    out: list[np.ndarray | None] = [None] * len(payloads)
    zstd = [k for k, (kind, _, _, _) in enumerate(payloads) if kind == "zstd"]
    try:
        if zstd:
            import zstandard
            sizes = np.array([payloads[k][1] for k in zstd], dtype="<u8").tobytes()
            frames = zstandard.ZstdDecompressor().multi_decompress_to_buffer(
                [payloads[k][3] for k in zstd], decompressed_sizes=sizes, threads=-1)
            for k, frame in zip(zstd, frames):
                out[k] = np.frombuffer(frame, dtype=np.uint8)
        for k, (kind, size, _, data) in enumerate(payloads):
            if kind == "lz4":
                import lz4.frame
                out[k] = np.frombuffer(lz4.frame.decompress(data), dtype=np.uint8)
            elif kind == "":
                out[k] = np.frombuffer(data, dtype=np.uint8)
    except Exception as error:  # noqa: BLE001 - any decoder failure means a corrupt chunk
        where = (f"the chunk at byte {starts[0] - 9}" if len(starts) == 1 else
                 f"one of the chunks at bytes {starts[0] - 9} to {starts[-1] - 9}")
        raise file.corrupt(f"{where} cannot be decompressed ({error})") from None
    for k, content in enumerate(out):
        if len(content) != payloads[k][1]:
            raise file.corrupt(f"the chunk at byte {starts[k] - 9} decompresses to "
                               f"{len(content)} bytes instead of {payloads[k][1]}")
    if file.crc_checked:
        return out
    crcs = _crc32s([content if payload[2] else b"" for payload, content in zip(payloads, out)])
    for start, payload, crc in zip(starts, payloads, crcs):
        file.crc(f"the chunk at byte {start - 9}", payload[2], crc)
    return out


def _batches(items: list, sizes: list[int]):
    """Consecutive runs of ``items``: at least :data:`_BATCH_CHUNKS` of them (many small chunks
    are decoded together, not one by one) and at most :data:`_BATCH_BYTES` beyond that."""
    batch, total = [], 0
    for item, size in zip(items, sizes):
        if len(batch) >= _BATCH_CHUNKS and total + size > _BATCH_BYTES:
            yield batch
            batch, total = [], 0
        batch.append(item)
        total += size
    if batch:
        yield batch


def _crc32s(buffers: list) -> list[int]:
    """``zlib.crc32`` of each buffer (MCAP's CRC), in threads: zlib releases the GIL."""
    if len(buffers) < 2:
        return [zlib.crc32(buffer) for buffer in buffers]
    with ThreadPoolExecutor(max_workers=min(len(buffers), os.cpu_count() or 1)) as pool:
        return list(pool.map(zlib.crc32, buffers))
