"""The Parquet encoder of a run's time series: a ``run_id`` column, then float columns, no nulls.

A ``timeseries.parquet`` has one shape: ``run_id`` (a string, dictionary-encoded with its one
entry), then the kept columns, all float64 or all float32, every value present. :class:`ParquetFile`
writes exactly that shape, row group by row group, as the Parquet format specifies it
(https://parquet.apache.org/docs/file-format/): one snappy-compressed PLAIN data page per column
per row group (``run_id``: a dictionary page and an RLE_DICTIONARY data page), min / max statistics
for the columns it is told to keep them for, and the footer in Thrift's compact protocol. The
Arrow schema rides in the footer's ``ARROW:schema`` entry, as Arrow's own writer stores it, so an
Arrow reader gets the same table back (``run_id`` a dictionary column, the schema's metadata).

It exists for speed. A general writer costs about 18 µs per column chunk whatever its length:
3 ms for a 100-row file of 119 columns, more than the physics of a 1 s run. The bytes of a file
here depend only on its columns' names, values and type, its run id and metadata: everything
that varies from file to file is a number in a fixed layout (a page's sizes, a chunk's offsets),
and the rest is put together once per set of column names. The float columns' pages (Snappy
compression included) and column chunks are written by one call of the plugin library's
``auv_parquet_columns`` (``src/parquet_pages.c``) per row group; where the library lacks it (or
``AUV_NATIVE_PARQUET=0`` is set) they are written here with Arrow's Snappy, the same layout with
other compressed bytes (Snappy encoders differ in the matches they pick; every reader decodes both).
"""

from __future__ import annotations

import ctypes
import functools
import os
import struct
import threading
from collections.abc import Collection, Mapping, Sequence
from typing import Any, BinaryIO

import numpy as np

from auv_env.core import plugin as _plugin

__all__ = ["CREATED_BY", "ParquetFile"]

#: the footer's ``created_by``
CREATED_BY = b"auv-testbed series writer"
_MAGIC = b"PAR1"

# Thrift compact protocol: a field's header byte is (id delta << 4) | type; the element types of lists
_I32, _BINARY, _STRUCT = 5, 8, 12
# Parquet's enums
_DOUBLE, _FLOAT, _BYTE_ARRAY = 5, 4, 6
_PLAIN, _RLE, _RLE_DICTIONARY = 0, 3, 8
_SNAPPY = 1


def _uvarint(n: int) -> bytes:
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


_ZZ = [_uvarint(n << 1) for n in range(1 << 13)]  # the small numbers' encodings (sizes, counts)


def _zz(n: int) -> bytes:
    """A non-negative i32 / i64 as the compact protocol writes it (zigzag, then a varint)."""
    if n < 8192:
        return _ZZ[n]
    v = n << 1
    if v < 1 << 21:  # three bytes: a file's offsets up to 1 MiB
        return bytes(((v & 0x7F) | 0x80, ((v >> 7) & 0x7F) | 0x80, v >> 14))
    return _uvarint(v)


def _binary(b: bytes) -> bytes:
    return _uvarint(len(b)) + b


def _list_header(size: int, kind: int) -> bytes:
    return bytes([(size << 4) | kind]) if size < 15 else bytes([0xF0 | kind]) + _uvarint(size)


def _levels(rows: int) -> bytes:
    """The definition levels of ``rows`` present values: one RLE run of 1s, with its length prefix."""
    run = _uvarint(rows << 1) + b"\x01"
    return struct.pack("<I", len(run)) + run


def _data_page_header(uncompressed: int, rows: int, encoding: int) -> tuple[bytes, bytes]:
    """A data page's PageHeader, in two parts: the compressed size goes between them (as ``_zz``)."""
    # 1: type DATA_PAGE, 2: uncompressed_page_size, then 3's header (compressed_page_size)
    head = b"\x15\x00" + b"\x15" + _zz(uncompressed) + b"\x15"
    tail = b"".join(
        (
            b"\x2c",  # 5: data_page_header
            b"\x15", _zz(rows),  # 1: num_values
            b"\x15", _zz(encoding),  # 2: encoding
            b"\x15\x06\x15\x06",  # 3, 4: definition / repetition level encodings: RLE
            b"\x00\x00",
        )
    )  # fmt: skip
    return head, tail


def _statistics(low: bytes, high: bytes) -> bytes:
    """A column chunk's Statistics struct: null_count 0, max_value, min_value, both exact."""
    return b"".join((b"\x36\x00", b"\x28", _binary(high), b"\x18", _binary(low), b"\x11\x11\x00"))


@functools.lru_cache(maxsize=64)
def _layout(names: tuple[str, ...], dtype: str) -> tuple[bytes, list[bytes], bytes, bytes]:
    """What every file with these columns shares: its schema, its chunks' fixed heads, orders.

    Returns the footer's schema field (a list of SchemaElement), each column's ColumnChunk head
    (up to its ``num_values``), the ``run_id`` chunk's head and the ``column_orders`` field.
    """
    kind = _DOUBLE if np.dtype(dtype) == np.float64 else _FLOAT
    string = b"\x25\x00\x4c\x1c\x00\x00"  # 6: converted_type UTF8, 10: logicalType STRING
    leaves = [b"\x15" + _zz(_BYTE_ARRAY) + b"\x25\x02\x18" + _binary(b"run_id") + string + b"\x00"]
    leaves += [b"\x15" + _zz(kind) + b"\x25\x02\x18" + _binary(n.encode()) + b"\x00" for n in names]
    root = b"\x35\x00\x18" + _binary(b"schema") + b"\x15" + _zz(len(names) + 1) + b"\x00"
    schema = b"\x19" + _list_header(len(leaves) + 1, _STRUCT) + root + b"".join(leaves)

    def head(name: str, physical: int, encodings: Sequence[int]) -> bytes:
        return b"".join(
            (
                b"\x26\x00",  # ColumnChunk 2: file_offset 0
                b"\x1c",  # 3: meta_data
                b"\x15", _zz(physical),  # 1: type
                b"\x19", _list_header(len(encodings), _I32), *(_zz(e) for e in encodings),  # 2: encodings
                b"\x19", _list_header(1, _BINARY), _binary(name.encode()),  # 3: path_in_schema
                b"\x15", _zz(_SNAPPY),  # 4: codec
                b"\x16",  # 5: num_values (what follows)
            )
        )  # fmt: skip

    heads = [head(n, kind, (_PLAIN, _RLE)) for n in names]
    run_id = head("run_id", _BYTE_ARRAY, (_PLAIN, _RLE, _RLE_DICTIONARY))
    orders = b"\x19" + _list_header(len(names) + 1, _STRUCT) + b"\x1c\x00\x00" * (len(names) + 1)
    return schema, heads, run_id, orders


# ColumnMetaData 13: encoding_stats (after its field header), then the ColumnMetaData's and the
# ColumnChunk's ends: one PLAIN data page; run_id: one PLAIN dictionary page, one RLE_DICTIONARY page
_FLOAT_TAIL = b"\x1c\x15\x00\x15\x00\x15\x02\x00" + b"\x00\x00"
_RUN_ID_TAIL = b"\x19\x2c\x15\x04\x15\x00\x15\x02\x00\x15\x00\x15\x10\x15\x02\x00" + b"\x00\x00"


class ParquetFile:
    """Writes one time-series file to an open binary file, a row group per :meth:`write_group`.

    A row group under 1 MiB is held until the next one or the footer and written with it: the
    whole file is written by :meth:`close` at the latest.

    Args:
        f: the binary file to write to (written at its current position, which is taken as 0).
        names: the float columns' names, in order (``run_id`` comes first, before them).
        dtype: their storage type, float64 or float32.
        run_id: the value of every row's ``run_id``.
        metadata: the footer's key-value metadata (the Arrow schema's metadata and
            ``ARROW:schema``), written in this order.
        stats: the float columns given min / max statistics (``run_id`` always has them).
    """

    def __init__(
        self,
        f: BinaryIO,
        names: Sequence[str],
        dtype: Any,
        run_id: str,
        metadata: Mapping[str, bytes],
        stats: Collection[str] = (),
    ):
        self._f = f
        self._names = tuple(names)
        self._dtype = np.dtype(dtype)
        self._schema, self._heads, self._run_id_head, self._orders = _layout(self._names, self._dtype.str)
        self._native = _native()  # the encoder of every row group of this file
        self._packed = _packed_heads(self._names, self._dtype.str) if self._native is not None else None
        self._stat_columns = _stat_columns(self._names, tuple(stats))
        self._run_id = run_id.encode()
        self._metadata = metadata
        self._groups: list[bytes] = []
        self._rows = 0
        self._offset = len(_MAGIC)
        # bytes not yet written: the magic, then a short row group until the next write or the
        # footer (a one-group file goes out in one write: a short run's file in one system call)
        self._held: list[bytes] = [_MAGIC]

    def write_group(self, block: np.ndarray) -> None:
        """Writes a (columns, rows) block of the file's dtype as the next row group (any memory layout).

        ``block``: an array, or blocks of its columns one after the other with a ``copy_into(out)``
        (:class:`auv_env.runs.logged.Stacked`).
        """
        rows = block.shape[1]
        if block.shape[0] != len(self._names) or rows == 0:
            raise ValueError(f"a row group is ({len(self._names)}, rows >= 1), not {block.shape}")
        native = self._native
        compress = native.snappy if native is not None else _snappy(asbytes=True)
        levels = _levels(rows)
        start = offset = self._offset
        pages: list[Any] = []  # bytes, and Arrow buffers (the compressed bodies)
        chunks: list[bytes] = []

        # run_id: a dictionary page of its one value, then every row's index into it (bit width 1)
        plain = struct.pack("<I", len(self._run_id)) + self._run_id
        body = compress(plain)
        dict_header = b"\x4c\x15\x02\x15\x00\x12\x00\x00"  # 7: one PLAIN value, not sorted
        dict_page = b"".join((b"\x15\x04\x15", _zz(len(plain)), b"\x15", _zz(len(body)), dict_header, body))
        indices, data_page, body_i = _index_page(rows, native is not None)  # the same for every file
        unc = len(dict_page) - len(body) + len(plain) + len(data_page) - body_i + len(indices)
        comp = len(dict_page) + len(data_page)
        chunks.append(
            b"".join(
                (
                    self._run_id_head, _zz(rows), b"\x16", _zz(unc), b"\x16", _zz(comp),
                    b"\x26", _zz(offset + len(dict_page)),  # 9: data_page_offset
                    b"\x26", _zz(offset),  # 11: dictionary_page_offset
                    b"\x1c", _statistics(self._run_id, self._run_id), _RUN_ID_TAIL,
                )
            )
        )  # fmt: skip
        offset += comp
        total_unc = unc

        # the columns' uncompressed pages (definition levels, then the values) in one array, then each
        # one compressed: the varying part of a column is its compressed size and its offset
        width = len(levels) + rows * self._dtype.itemsize
        raw, raw_at = _scratch_at(len(self._names) * width)
        raw = raw.reshape(len(self._names), width)
        raw[:, : len(levels)] = np.frombuffer(levels, np.uint8)
        values = raw[:, len(levels) :].view(self._dtype)
        if hasattr(block, "copy_into"):  # blocks of columns one after the other (logged.Stacked)
            block.copy_into(values)
        else:
            np.copyto(values, block)  # any layout: a transposed view copies once
        changed: dict[int, bytes] = {}  # the tails of the columns with statistics (the others: plain)
        for c in self._stat_columns:
            if (low_high := _low_high(values[c])) is not None:
                changed[c] = b"\x3c" + _statistics(*low_high) + b"\x19" + _FLOAT_TAIL  # 12: statistics, 13
        page_head, page_tail = _data_page_header(width, rows, _PLAIN)
        count = _zz(rows) + b"\x16"  # 5: num_values, then 6's header
        pages += (dict_page, data_page)
        if native is not None:  # the columns' pages and chunks in one call of the plugin library's
            packed = _packed_tails(len(self._names), tuple(sorted(changed.items())))
            body, meta, unc = native.columns(
                raw, raw_at, page_head, page_tail, self._packed, count, packed, offset
            )
            pages.append(body)
            chunks.append(meta)
            offset += len(body)
            total_unc += unc
        else:
            bodies = list(map(_snappy(asbytes=len(raw) * width < _JOINED), raw))
            fixed = len(page_head) + len(page_tail) + width
            tails = [changed.get(c, _PLAIN_TAIL) for c in range(len(self._names))]
            for head, tail, body in zip(self._heads, tails, bodies, strict=True):
                compressed = _zz(len(body))
                unc = fixed + len(compressed)
                size = unc - width + len(body)
                sizes = (_zz(unc), b"\x16", _zz(size), b"\x26", _zz(offset))
                chunks.append(b"".join((head, count, *sizes, tail)))
                pages += (page_head, compressed, page_tail, body)
                offset += size
                total_unc += unc

        if offset - start < _JOINED:  # held: written with what comes next
            self._held.append(b"".join(pages))
            if sum(map(len, self._held)) >= _JOINED:
                self._write_held()
        else:  # a long row group: its pages as they are, not copied into one more buffer
            self._f.writelines([*self._held, *pages])
            self._held = []
        self._groups.append(
            b"".join(
                (
                    b"\x19", _list_header(len(self._names) + 1, _STRUCT), *chunks,  # 1: columns
                    b"\x16", _zz(total_unc),  # 2: total_byte_size
                    b"\x16", _zz(rows),  # 3: num_rows
                    b"\x26", _zz(start),  # 5: file_offset
                    b"\x16", _zz(offset - start),  # 6: total_compressed_size
                    b"\x14", _zz(len(self._groups)),  # 7: ordinal
                    b"\x00",
                )
            )
        )  # fmt: skip
        self._offset = offset
        self._rows += rows

    def close(self) -> None:
        """Writes what is held, the footer (the metadata) and the closing magic; the file stays open."""
        kv = [b"\x18%s\x18%s\x00" % (_binary(k.encode()), _binary(v)) for k, v in self._metadata.items()]
        footer = b"".join(
            (
                b"\x15", _zz(2),  # 1: version
                self._schema,  # 2: schema
                b"\x16", _zz(self._rows),  # 3: num_rows
                b"\x19", _list_header(len(self._groups), _STRUCT), *self._groups,  # 4: row_groups
                b"\x19", _list_header(len(kv), _STRUCT), *kv,  # 5: key_value_metadata
                b"\x18", _binary(CREATED_BY),  # 6: created_by
                self._orders,  # 7: column_orders (TYPE_ORDER each)
                b"\x00",
            )
        )  # fmt: skip
        self._held.append(footer + struct.pack("<I", len(footer)) + _MAGIC)
        self._write_held()

    def _write_held(self) -> None:
        if len(self._held) == 1:
            self._f.write(self._held[0])
        else:
            self._f.writelines(self._held)
        self._held = []


def _pack(parts: Sequence[bytes]) -> tuple[bytes, np.ndarray]:
    """Byte strings as one, with where each starts (and the last ends): int32, ``len(parts) + 1``."""
    at = np.zeros(len(parts) + 1, np.int32)
    np.cumsum([len(p) for p in parts], out=at[1:])
    return b"".join(parts), at


#: a float column's ColumnChunk tail without statistics: 13: encoding_stats (delta 4 from 9), the ends
_PLAIN_TAIL = b"\x49" + _FLOAT_TAIL


@functools.lru_cache(maxsize=64)
def _stat_columns(names: tuple[str, ...], stats: tuple[str, ...]) -> list[int]:
    return [c for c, n in enumerate(names) if n in stats]


@functools.lru_cache(maxsize=64)
def _plain_tails(ncol: int) -> tuple[bytes, np.ndarray]:
    return _pack([_PLAIN_TAIL] * ncol)


@functools.lru_cache(maxsize=64)
def _packed_tails(ncol: int, changed: tuple[tuple[int, bytes], ...]) -> tuple[bytes, np.ndarray, int]:
    """:func:`_pack` of ``ncol`` plain tails, those of ``changed`` in their place; the positions' address.

    ``changed``: (column, tail) pairs in column order. The address is what the library is given.
    Kept: a sweep's runs of one duration have the same statistics of ``t``, so the same tails.
    """
    plain, at = _plain_tails(ncol)
    if changed:
        pieces, taken, at = [], 0, at.copy()
        size = len(_PLAIN_TAIL)
        for c, tail in changed:
            pieces += (plain[taken : c * size], tail)
            taken = (c + 1) * size
            at[c + 1 :] += len(tail) - size
        pieces.append(plain[taken:])
        plain = b"".join(pieces)
    return plain, at, at.ctypes.data


@functools.lru_cache(maxsize=64)
def _index_page(rows: int, native: bool) -> tuple[bytes, bytes, int]:
    """The ``run_id`` column's indices (every row's 0, bit width 1), their data page, its body's size."""
    indices = _levels(rows) + b"\x01" + _uvarint(rows << 1) + b"\x00"
    lib = _native() if native else None
    body = lib.snappy(indices) if lib is not None else bytes(_snappy(asbytes=True)(indices))
    head, tail = _data_page_header(len(indices), rows, _RLE_DICTIONARY)
    return indices, head + _zz(len(body)) + tail + body, len(body)


@functools.lru_cache(maxsize=64)
def _packed_heads(names: tuple[str, ...], dtype: str) -> tuple[bytes, np.ndarray, int]:
    heads, at = _pack(_layout(names, dtype)[1])
    return heads, at, at.ctypes.data


class _Native:
    """The plugin library's Snappy and float column chunks (``src/parquet_pages.c``), through ctypes."""

    def __init__(self, lib: Any):
        p, i, i64 = ctypes.c_void_p, ctypes.c_int, ctypes.c_int64
        self._snappy = lib.auv_snappy
        self._snappy.argtypes, self._snappy.restype = [ctypes.c_char_p, i64, p], i64
        self._columns = lib.auv_parquet_columns
        self._columns.argtypes = [p, i, i, ctypes.c_char_p, i, ctypes.c_char_p, i, ctypes.c_char_p, p]
        self._columns.argtypes += [ctypes.c_char_p, i, ctypes.c_char_p, p, i64, p, i64, p, i64, p]
        self._columns.restype = i
        self._bound = lib.auv_snappy_bound
        self._bound.argtypes, self._bound.restype = [i64], i64

    def bound(self, n: int) -> int:
        """The room ``auv_snappy`` needs for ``n`` bytes of input (what it may write or touch)."""
        return self._bound(n)

    def snappy(self, data: bytes) -> bytes:
        """``data`` compressed (a Snappy stream, as Parquet's SNAPPY codec stores a page)."""
        buf, at = _scratch_at(self.bound(len(data)), "snappy")
        return buf[: self._snappy(data, len(data), at)].tobytes()

    def columns(
        self,
        raw: np.ndarray,
        raw_at: int,
        page_head: bytes,
        page_tail: bytes,
        heads: tuple[bytes, np.ndarray, int],
        count: bytes,
        tails: tuple[bytes, np.ndarray, int],
        offset: int,
    ) -> tuple[memoryview, bytes, int]:
        """(pages, column chunks, uncompressed size) of the columns whose pages are ``raw``'s rows.

        ``raw_at``: the address of ``raw``'s first byte (a C-contiguous array). ``heads`` and
        ``tails``: each column's chunk head and tail, packed (:func:`_pack`), with the address of
        the positions' array.

        The pages are a view of this thread's buffer, valid until the next call.
        """
        ncol, width = raw.shape
        head_bytes, _, head_at = heads
        tail_bytes, _, tail_at = tails
        cap = ncol * (len(page_head) + len(page_tail) + 10 + self.bound(width))
        pages, pages_at = _scratch_at(cap, "pages")
        room = len(head_bytes) + len(tail_bytes) + ncol * (len(count) + 32)
        meta, meta_at = _scratch_at(room, "meta")
        out, out_at = _scratch_at(24, "out")  # this thread's own (threads may encode files at once)
        status = self._columns(
            raw_at, ncol, width, page_head, len(page_head), page_tail, len(page_tail),
            head_bytes, head_at, count, len(count), tail_bytes, tail_at, offset,
            pages_at, cap, meta_at, room, out_at,
        )  # fmt: skip
        out = out.view(np.int64)
        if status:  # the capacities above are the most the library writes
            raise RuntimeError("auv_parquet_columns: the buffers are too small (an encoder bug)")
        return memoryview(pages)[: out[0]], meta[: out[1]].tobytes(), int(out[2])


@functools.cache
def _native() -> _Native | None:
    """The plugin library's encoder, or None where the library lacks it (then Arrow's Snappy, in Python)."""
    if os.environ.get("AUV_NATIVE_PARQUET") == "0":
        return None
    try:
        return _Native(ctypes.CDLL(str(_plugin.load_plugin())))
    except (AttributeError, OSError):
        return None


@functools.cache
def _snappy(asbytes: bool) -> Any:
    """Snappy compression of a bytes-like object (Arrow's codec: pyarrow is a dependency).

    ``asbytes``: to ``bytes`` (cheaper for a short row group's pages); else to an Arrow buffer from
    Arrow's memory pool, which reuses its memory: a long row group's pages then cost no fresh pages
    of memory, and no copy into ``bytes``.
    """
    import pyarrow as pa

    return functools.partial(pa.Codec("snappy").compress, asbytes=asbytes)


#: a row group up to this size is written as one joined buffer, a longer one page by page [bytes]
_JOINED = 1 << 20
_LOCAL = threading.local()


def _scratch_at(size: int, name: str = "buf") -> tuple[np.ndarray, int]:
    """:func:`_scratch` and its first byte's address (for the library: a ctypes view costs 2 us)."""
    buf = _scratch(size, name)
    return buf, getattr(_LOCAL, name + " at")


def _scratch(size: int, name: str = "buf") -> np.ndarray:
    """A reusable byte array of ``size`` bytes, one per thread and name (the pages of a row group).

    A fresh array of a long row group's size (9.4 MB at 10,000 rows of 119 float64 columns) is
    new memory from the system every time, and its first touch costs more than the copy.
    """
    buf = getattr(_LOCAL, name, None)
    if buf is None or buf.size < size:
        buf = np.empty(size, np.uint8)
        setattr(_LOCAL, name, buf)
        setattr(_LOCAL, name + " at", buf.ctypes.data)
    return buf[:size]


def _low_high(values: np.ndarray) -> tuple[bytes, bytes] | None:
    """The PLAIN bytes of a float column's min and max over its non-NaN values (None: all NaN).

    A zero minimum is written -0.0 and a zero maximum +0.0, as the format asks of floats.
    """
    low, high = values.min(), values.max()  # NaN if there is one: then over the others
    if low != low or high != high:
        finite = values[~np.isnan(values)]
        if not finite.size:
            return None
        low, high = finite.min(), finite.max()
    if low == 0:
        low = -values.dtype.type(0.0)
    if high == 0:
        high = values.dtype.type(0.0)
    return low.tobytes(), high.tobytes()
